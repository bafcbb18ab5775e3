#include "tandem/runtime/chain_timing.hpp"

namespace tandem::runtime {

nlohmann::json ChainTiming::to_json(const PeriodicClock* clock, double rate_hz) const {
  const LatencySummary lat = latency();
  nlohmann::json timing;
  timing["state_to_rotor_cmd_latency_us"] = {{"p50", lat.p50_us}, {"p99", lat.p99_us}, {"p99_9", lat.p999_us}, {"max", lat.max_us},
                                             {"mean", lat.mean_us}, {"samples", lat.samples},
                                             {"percentiles", lat.percentiles_us}};
  timing["deadline_misses"] = deadline_misses_;
  timing["late_commands"] = late_commands_;
  timing["missing_commands"] = missing_commands_;
  timing["overruns"] = clock ? clock->overruns() : 0;   // times the clock resumed from now
  nlohmann::json stalls = nlohmann::json::array();
  if (clock) {
    for (const auto& [step, behind_ns] : clock->stalls()) {
      stalls.push_back({{"step", step}, {"t_s", static_cast<double>(step) / rate_hz},
                        {"behind_ms", static_cast<double>(behind_ns) / 1e6}});
    }
  }
  timing["stalls"] = stalls;   // the first PeriodicClock::kStallsKept overruns
  timing["rate_hz"] = rate_hz;
  return timing;
}

}  // namespace tandem::runtime
