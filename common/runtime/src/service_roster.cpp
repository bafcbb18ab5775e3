#include "tandem/runtime/service_roster.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace tandem::runtime {

std::vector<std::string> expected_services(const std::string& spec, int uav_count, const std::string& recorder) {
  std::vector<std::string> names;
  if (spec == "none") return names;
  if (spec != "default") {
    std::stringstream ss(spec);
    for (std::string item; std::getline(ss, item, ',');) if (!item.empty()) names.push_back(item);
  } else {
    names = {"force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator"};
    for (int i = 1; i <= uav_count; ++i) names.push_back("agent-" + std::to_string(i));
  }
  // A recorder must be matched before step 0, or the recording would miss the first samples.
  if (!recorder.empty() && std::find(names.begin(), names.end(), recorder) == names.end()) names.push_back(recorder);
  return names;
}

bool ServiceRoster::all_ready(const std::vector<std::string>& names) const {
  return std::all_of(names.begin(), names.end(), [&](const std::string& s) {
    const auto it = entries_.find(s);
    return it != entries_.end() && it->second.state >= static_cast<uint8_t>(msg::ServiceState::ready);
  });
}

std::string ServiceRoster::unheard(const std::vector<std::string>& names) const {
  std::string missing;
  for (const auto& s : names) {
    if (!entries_.count(s)) missing += (missing.empty() ? "" : ", ") + s;
  }
  return missing;
}

std::map<std::string, uint64_t> ServiceRoster::samples_rejected() const {
  std::map<std::string, uint64_t> out;
  for (const auto& [service, entry] : entries_) out[service] = entry.samples_rejected;
  return out;
}

SimClockFile SimClockFile::from_environment() {
  const char* f = std::getenv("TANDEM_SIM_CLOCK_FILE");
  return SimClockFile(f ? std::string(f) : std::string());
}

void SimClockFile::publish(long long next_step, double dt_s) const {
  if (path_.empty() || next_step % 20 != 0) return;
  const std::string tmp = path_ + ".tmp";
  if (std::FILE* f = std::fopen(tmp.c_str(), "w")) {
    std::fprintf(f, "%.6f\n", static_cast<double>(next_step) * dt_s);
    std::fclose(f);
    std::rename(tmp.c_str(), path_.c_str());
  }
}

}  // namespace tandem::runtime
