// Shared by the fuzz targets: turning an unexpected outcome into a crash libFuzzer records.
#pragma once

#include <cxxabi.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <typeinfo>

namespace tandem::fuzz {

inline std::string demangle(const std::type_info& type) {
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> name(
      abi::__cxa_demangle(type.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? std::string(name.get()) : std::string(type.name());
}

/// Aborts with a message: libFuzzer saves the input as crash-<sha1> and prints the stack, so a
/// broken contract is reported exactly like a memory error.
[[noreturn]] inline void violated(const std::string& what) {
  std::fprintf(stderr, "\n==== fuzz contract violated: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace tandem::fuzz
