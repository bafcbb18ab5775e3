// Helpers the stages' sources share (not part of the library's interface).
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "tandem/chain/stages.hpp"

namespace tandem::chain::detail {

inline control::Vec3 vec(const std::array<double, 3>& a) { return to_vec3(a); }

/// Orders per-UAV (or per-sensor) samples by id 1..N and checks that each id appears once.
/// A fixed array (N <= control::kMaxUavs, which Params validation guarantees): no allocation on
/// the step path.
template <class Sample, class IdOf>
std::array<const Sample*, control::kMaxUavs> by_id(const std::vector<Sample>& samples, int count, IdOf id_of,
                                                   const char* what) {
  if (static_cast<int>(samples.size()) != count || count > control::kMaxUavs) {
    throw std::invalid_argument(std::string(what) + ": got " + std::to_string(samples.size()) +
                                " samples, expected " + std::to_string(count));
  }
  std::array<const Sample*, control::kMaxUavs> ordered{};
  for (const Sample& s : samples) {
    const int id = id_of(s);
    if (id < 1 || id > count || ordered[id - 1]) {
      throw std::invalid_argument(std::string(what) + ": id " + std::to_string(id) +
                                  " is out of range or repeated: expected each of 1.." +
                                  std::to_string(count) + " once");
    }
    ordered[id - 1] = &s;
  }
  return ordered;
}


}  // namespace tandem::chain::detail
