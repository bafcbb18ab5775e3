// security_intruder: a rogue participant for the DDS Security tests. It tries to fly the
// payload away: fake human forces (tandem/human_wrench), fake force-torque readings
// (tandem/ft_raw) and fake rotor commands (tandem/rotor_cmd), written at about 1 kHz.
//
//   security_intruder --dds fastdds|cyclonedds --duration-s S [--enclave DIR] [--listen-only]
//
//   --enclave DIR   run with DDS Security as the identity in DIR (an enclave of some keystore:
//                   another CA's, or a Tandem one whose grant lacks these topics); without it
//                   the participant has no certificate at all
//   --duration-s S  stop after S seconds, or earlier on SIGTERM/SIGINT
//   --listen-only   create no writers: only count heartbeats (the control case showing that
//                   this program does reach the services when nothing keeps it out)
//   --read TOPIC    also try to create a tandem::Allocation reader on TOPIC (repeatable): the
//                   outcome is under "readers" ("created" or "refused: ...")
//
// Prints one JSON object on stdout at the end:
//   {"participant": "ok"|"refused: ...", "security_active": bool, "writers": {topic: "created"|"refused: ..."},
//    "readers": {topic: "created"|"refused: ..."},
//    "written": N, "max_matched_readers": {topic: N}, "heartbeats": N, "heartbeat_writers": N,
//    "dds_libraries_mapped": [path]}   (the vendor libraries in /proc/self/maps)
// A writer with zero matched readers delivered its samples to nobody. Exits 0 whatever DDS
// Security did to it (refusals are the expected outcome); 2 on a bad command line.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"

namespace {

std::atomic<bool> g_stop{false};

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// The vendor libraries this process has mapped (/proc/self/maps): which vendor it really ran on.
std::set<std::string> mapped_dds_libraries() {
  std::set<std::string> out;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto path = line.find('/');
    if (path == std::string::npos) continue;
    const std::string file = line.substr(path);
    if (file.find("libfastrtps") != std::string::npos || file.find("libddsc") != std::string::npos) out.insert(file);
  }
  return out;
}

int usage(const char* why) {
  std::fprintf(stderr, "security_intruder: %s\nusage: security_intruder --dds VENDOR --duration-s S "
                       "[--enclave DIR] [--listen-only] [--read TOPIC]... [--name NAME]\n", why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::optional<std::string> vendor_name;
  std::string enclave, name = "intruder";
  double duration_s = 0;
  bool listen_only = false;
  std::vector<std::string> read_topics;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) std::exit(usage(("missing value for " + arg).c_str()));
      return argv[++i];
    };
    if (arg == "--dds") vendor_name = value();
    else if (arg == "--enclave") enclave = value();
    else if (arg == "--name") name = value();
    else if (arg == "--duration-s") duration_s = std::atof(value().c_str());
    else if (arg == "--listen-only") listen_only = true;
    else if (arg == "--read") read_topics.push_back(value());
    else if (arg == "--help" || arg == "-h") {
      usage("a rogue participant for the DDS Security tests");
      return 0;
    }
    else return usage(("unknown option " + arg).c_str());
  }
  if (!(duration_s > 0)) return usage("--duration-s must be a positive number of seconds");
  std::signal(SIGTERM, [](int) { g_stop.store(true); });
  std::signal(SIGINT, [](int) { g_stop.store(true); });

  tandem::bus::ParticipantConfig pc;
  pc.domain_id = tandem::bus::resolve_domain_id(0);
  pc.name = name;
  pc.security_dir = enclave;
  std::string participant_status = "ok";
  std::map<std::string, std::string> writer_status, reader_status;
  std::map<std::string, int> max_matched;
  long long written = 0, heartbeats = 0;
  int heartbeat_writers = 0;
  bool security_active = false;
  try {
    const auto vendor = tandem::bus::resolve_vendor(vendor_name);
    auto participant = tandem::bus::Participant::create(vendor, pc);
    security_active = participant.security_active();
    tandem::bus::Qos qos;  // reliable, as the lockstep services' readers
    qos.history_depth = 64;
    tandem::bus::Qos hb_qos;
    std::optional<tandem::bus::Reader<tandem::msg::Heartbeat>> hb_reader;
    try {
      hb_reader.emplace(participant.reader<tandem::msg::Heartbeat>("tandem/heartbeat", hb_qos));
    } catch (const tandem::bus::BusError& e) {
      writer_status["tandem/heartbeat (reader)"] = std::string("refused: ") + e.what();
    }
    std::optional<tandem::bus::Writer<tandem::msg::HumanWrench>> wrench;
    std::optional<tandem::bus::Writer<tandem::msg::FtRaw>> ft;
    std::optional<tandem::bus::Writer<tandem::msg::RotorCmd>> rotor;
    auto attempt = [&](const std::string& topic, auto& slot, auto tag) {
      using T = decltype(tag);
      try {
        slot.emplace(participant.writer<T>(topic, qos));
        writer_status[topic] = "created";
        max_matched[topic] = 0;
      } catch (const tandem::bus::BusError& e) {
        writer_status[topic] = std::string("refused: ") + e.what();
      }
    };
    if (!listen_only) {
      attempt("tandem/human_wrench", wrench, tandem::msg::HumanWrench{});
      attempt("tandem/ft_raw", ft, tandem::msg::FtRaw{});
      attempt("tandem/rotor_cmd", rotor, tandem::msg::RotorCmd{});
    }
    std::vector<tandem::bus::Reader<tandem::msg::Allocation>> readers;
    for (const std::string& topic : read_topics) {
      try {
        readers.push_back(participant.reader<tandem::msg::Allocation>(topic, qos));
        reader_status[topic] = "created";
      } catch (const tandem::bus::BusError& e) {
        reader_status[topic] = std::string("refused: ") + e.what();
      }
    }
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
    long long step = 0;
    while (std::chrono::steady_clock::now() < end && !g_stop.load()) {
      // Plausible values for the steps the system is at, so that a sample that got through
      // would be taken: a steady 40 N push and rotors at full speed on UAV 1.
      ++step;
      if (wrench) {
        tandem::msg::HumanWrench w;
        w.header.seq = static_cast<uint64_t>(step);
        w.header.step = step;
        w.force_n = {40.0, 0.0, 0.0};
        w.tared = true;
        wrench->write(w);
        ++written;
        max_matched["tandem/human_wrench"] = std::max(max_matched["tandem/human_wrench"], wrench->status().matched_readers);
      }
      if (ft) {
        tandem::msg::FtRaw f;
        f.sensor_id = 1;
        f.header.seq = static_cast<uint64_t>(step);
        f.header.step = step;
        f.force_n = {40.0, 0.0, 0.0};
        ft->write(f);
        ++written;
        max_matched["tandem/ft_raw"] = std::max(max_matched["tandem/ft_raw"], ft->status().matched_readers);
      }
      if (rotor) {
        tandem::msg::RotorCmd r;
        r.uav_id = 1;
        r.header.seq = static_cast<uint64_t>(step);
        r.header.step = step;
        r.rotor_speed_radps = {900.0, 900.0, 900.0, 900.0};
        rotor->write(r);
        ++written;
        max_matched["tandem/rotor_cmd"] = std::max(max_matched["tandem/rotor_cmd"], rotor->status().matched_readers);
      }
      if (hb_reader) {
        tandem::msg::Heartbeat hb;
        while (hb_reader->take(hb)) ++heartbeats;
        heartbeat_writers = std::max(heartbeat_writers, hb_reader->status().matched_writers);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  } catch (const tandem::bus::BusError& e) {
    participant_status = std::string("refused: ") + e.what();
  }
  std::string out = "{\"participant\": " + json_string(participant_status) +
                    ", \"security_active\": " + (security_active ? "true" : "false") + ", \"writers\": {";
  bool first = true;
  for (const auto& [topic, status] : writer_status) {
    out += std::string(first ? "" : ", ") + json_string(topic) + ": " + json_string(status);
    first = false;
  }
  out += "}, \"readers\": {";
  first = true;
  for (const auto& [topic, status] : reader_status) {
    out += std::string(first ? "" : ", ") + json_string(topic) + ": " + json_string(status);
    first = false;
  }
  out += "}, \"written\": " + std::to_string(written) + ", \"max_matched_readers\": {";
  first = true;
  for (const auto& [topic, n] : max_matched) {
    out += std::string(first ? "" : ", ") + json_string(topic) + ": " + std::to_string(n);
    first = false;
  }
  out += "}, \"heartbeats\": " + std::to_string(heartbeats) +
         ", \"heartbeat_writers\": " + std::to_string(heartbeat_writers) + ", \"dds_libraries_mapped\": [";
  first = true;
  for (const std::string& library : mapped_dds_libraries()) {
    out += std::string(first ? "" : ", ") + json_string(library);
    first = false;
  }
  out += "]}";
  std::printf("%s\n", out.c_str());
  return 0;
}
