// Latency statistics of a realtime run.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace tandem::runtime {

struct LatencySummary {
  double p50_us = 0.0, p99_us = 0.0, p999_us = 0.0, max_us = 0.0, mean_us = 0.0;
  std::size_t samples = 0;
  /// The 0th, 1st, ... 100th percentile (101 values; empty without samples): a CDF that
  /// tandem bench plots.
  std::vector<double> percentiles_us;
};

/// Nearest-rank percentiles of the given latencies (nanoseconds).
inline LatencySummary summarize_latencies(std::vector<int64_t> ns) {
  LatencySummary s;
  s.samples = ns.size();
  if (ns.empty()) return s;
  std::sort(ns.begin(), ns.end());
  const auto at = [&](double q) {
    const std::size_t rank = static_cast<std::size_t>(q * static_cast<double>(ns.size() - 1) + 0.5);
    return static_cast<double>(ns[std::min(rank, ns.size() - 1)]) / 1000.0;
  };
  s.p50_us = at(0.50);
  s.p99_us = at(0.99);
  s.p999_us = at(0.999);   // what loss detection must stay above (docs/failsafe.md)
  s.max_us = static_cast<double>(ns.back()) / 1000.0;
  double sum = 0.0;
  for (int64_t v : ns) sum += static_cast<double>(v);
  s.mean_us = sum / static_cast<double>(ns.size()) / 1000.0;
  s.percentiles_us.reserve(101);
  for (int i = 0; i <= 100; ++i) s.percentiles_us.push_back(at(i / 100.0));
  return s;
}

}  // namespace tandem::runtime
