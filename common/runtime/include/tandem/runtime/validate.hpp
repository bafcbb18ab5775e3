// Generic sample validation over the generated visit(): every floating-point field must be
// finite, and within the physical bounds its unit allows (the IDL puts the unit in the field
// name: position_m, rotor_speed_radps). Services add their own checks on top (docs/failsafe.md).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <numbers>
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
/// Bounds by unit suffix. Generous on purpose: they catch garbage (a corrupted or uninitialised
/// value, a unit mix-up by orders of magnitude), not a controller's limits.
struct UnitBound {
  const char* suffix;
  double min, max;
  const char* expected;
};
// Angles are not wrapped anywhere (the plant integrates the Euler angles, the command filter
// follows them): an unwrapped angle of a tumbling or yawing vehicle grows without a periodic
// bound, and wrapping it where it is consumed would change what the controllers compute. Its
// physical bound is what the fastest rotation allowed (the _radps bound) accumulates over the
// longest time allowed (the _s bound): 1e4 rad/s * 1e7 s = 1e11 rad, where a double still
// resolves 1.5e-5 rad.
inline constexpr double kMaxRateRadps = 1e4;
inline constexpr double kMaxTimeS = 1e7;
inline constexpr double kMaxAngleRad = kMaxRateRadps * kMaxTimeS;
// Longest suffixes first; the leading '_' already keeps "_ns" from matching "_s" and so on.
inline constexpr UnitBound kUnitBounds[] = {
    {"_radps2", -1e6, 1e6, "|v| <= 1e+06 (rad/s^2)"},
    {"_radps", -kMaxRateRadps, kMaxRateRadps, "|v| <= 10000 (rad/s)"},   // rotor speeds too
    {"_mps2", -1e4, 1e4, "|v| <= 10000 (m/s^2)"},
    {"_rad", -kMaxAngleRad, kMaxAngleRad, "|v| <= 1e+11 (rad: 1e4 rad/s for 1e7 s)"},  // unwrapped
    {"_mps", -1e3, 1e3, "|v| <= 1000 (m/s)"},
    {"_nm", -1e5, 1e5, "|v| <= 100000 (N m)"},
    {"_ns", -1e7, 1e7, "|v| <= 1e+07 (N s)"},         // impulses
    {"_m", -1e4, 1e4, "|v| <= 10000 (m)"},
    {"_n", -1e5, 1e5, "|v| <= 100000 (N)"},
    {"_s", 0.0, kMaxTimeS, "0 <= v <= 1e+07 (s)"},           // times: never negative
};

inline const UnitBound* unit_bound(const char* field) {
  const std::size_t n = std::strlen(field);
  for (const auto& b : kUnitBounds) {
    const std::size_t m = std::strlen(b.suffix);
    if (n > m && std::strcmp(field + n - m, b.suffix) == 0) return &b;
  }
  return nullptr;
}

// The path to a value, kept on the stack and turned into text only for the message.
struct FieldPath {
  const FieldPath* parent;
  const char* name;          // a field (index < 0) ...
  std::ptrdiff_t index;      // ... or an element of the parent array
  std::string text() const {
    std::string out = parent ? parent->text() : std::string();
    if (index >= 0) return out + "[" + std::to_string(index) + "]";
    return out.empty() ? std::string(name) : out + "." + name;
  }
};

template <class T>
void find_out_of_bounds(const FieldPath& path, const UnitBound* bound, const T& value, std::optional<std::string>& bad) {
  if (bad) return;
  if constexpr (std::is_floating_point_v<T>) {
    const double v = static_cast<double>(value);
    const bool ok = std::isfinite(v) && (!bound || (v >= bound->min && v <= bound->max));
    if (!ok) {
      char number[32];
      std::snprintf(number, sizeof number, "%g", v);
      bad = path.text() + " = " + number + " is out of bounds: expected " +
            (bound ? bound->expected : "a finite value (no bound for its unit)");
    }
  } else if constexpr (is_std_array<T>::value) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      find_out_of_bounds(FieldPath{&path, nullptr, static_cast<std::ptrdiff_t>(i)}, bound, value[i], bad);
    }
  } else if constexpr (Visitable<T>) {
    // Integer fields are not checked: they are ids, counters and wall-clock stamps.
    value.visit([&](const char* field, const auto& v) {
      find_out_of_bounds(FieldPath{&path, field, -1}, unit_bound(field), v, bad);
    });
  }
}
}  // namespace detail

/// The first floating-point field that is not finite or outside the bound of its unit suffix
/// (detail::kUnitBounds; fields without a known suffix must be finite), as
/// "rotor_speed_radps[2] = 1e+12 is out of bounds: expected |v| <= 10000 (rad/s)", or nullopt.
template <class T>
std::optional<std::string> first_out_of_bounds(const T& sample) {
  std::optional<std::string> bad;
  sample.visit([&](const char* field, const auto& v) {
    detail::find_out_of_bounds(detail::FieldPath{nullptr, field, -1}, detail::unit_bound(field), v, bad);
  });
  return bad;
}

/// The first non-finite field of a sample ("force_n[1] = nan"), or nullopt if all are finite.
template <class T>
std::optional<std::string> first_non_finite(const T& sample) {
  std::optional<std::string> bad;
  sample.visit([&](const char* field, const auto& v) { detail::find_non_finite(field, v, bad); });
  return bad;
}

}  // namespace tandem::runtime
