// The one way the control library rejects a parameter: std::invalid_argument naming the class,
// the parameter, its value (all digits) and what was expected.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control::detail {

inline constexpr const char* kAxis[3] = {"x", "y", "z"};

[[noreturn]] inline void reject_parameter(const char* owner, const std::string& name, double value,
                                          const char* expected) {
  std::ostringstream msg;
  msg.precision(17);
  msg << owner << ": " << name << " = " << value << " (expected " << expected << ")";
  throw std::invalid_argument(msg.str());
}

}  // namespace tandem::control::detail
