// Generic sample validation over the generated visit(): every floating-point field must be
// finite. Services add their physical bounds on top (see docs/failsafe.md).
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <type_traits>

namespace tandem::runtime {

namespace detail {
template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};

template <class T>
concept Visitable = requires(const T& t) { t.visit([](const char*, const auto&) {}); };

template <class T>
void find_non_finite(const char* name, const T& value, std::optional<std::string>& bad) {
  if (bad) return;
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) bad = std::string(name) + " = " + std::to_string(value);
  } else if constexpr (is_std_array<T>::value) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      find_non_finite((std::string(name) + "[" + std::to_string(i) + "]").c_str(), value[i], bad);
    }
  } else if constexpr (Visitable<T>) {
    value.visit([&](const char* field, const auto& v) {
      find_non_finite((std::string(name) + "." + field).c_str(), v, bad);
    });
  }
}
}  // namespace detail

/// The first non-finite field of a sample ("force_n[1] = nan"), or nullopt if all are finite.
template <class T>
std::optional<std::string> first_non_finite(const T& sample) {
  std::optional<std::string> bad;
  sample.visit([&](const char* field, const auto& v) { detail::find_non_finite(field, v, bad); });
  return bad;
}

}  // namespace tandem::runtime
