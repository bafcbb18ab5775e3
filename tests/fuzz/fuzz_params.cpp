// Fuzz target for tandem::config::params_from_yaml, including the --set path.
//
// Input: a YAML parameter document, optionally followed by --set items, each introduced by a
// NUL byte:  <yaml> \0 <dotted.key=value> \0 <dotted.key=value> ...
// NUL cannot appear in a YAML document or on a command line, so the split never steals a
// character the loader could have seen, and libFuzzer inserts the byte readily.
//
// Contract: the loader returns, or throws tandem::config::ConfigError; any other exception, a
// crash, a hang or a sanitizer report is a bug. On success, params_to_yaml() must load back to
// the same parameters (the round trip that config.hpp promises for every valid value).
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "tandem/config/config.hpp"

namespace {

using tandem::config::ConfigError;

void check_round_trip(const tandem::control::Params& params) {
  const std::string text = tandem::config::params_to_yaml(params);
  std::string again;
  try {
    again = tandem::config::params_to_yaml(tandem::config::params_from_yaml(text, "round-trip"));
  } catch (const ConfigError& e) {
    tandem::fuzz::violated("params_to_yaml output does not load back: " + std::string(e.what()) +
                           "\n---- emitted:\n" + text);
  }
  if (again != text)
    tandem::fuzz::violated("params round trip changed the parameters\n---- first:\n" + text +
                           "---- second:\n" + again);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::size_t end = input.find('\0');
  const std::string_view yaml = input.substr(0, end);
  std::vector<std::string> sets;
  while (end != std::string_view::npos) {
    const std::size_t start = end + 1;
    end = input.find('\0', start);
    sets.emplace_back(input.substr(start, end == std::string_view::npos ? end : end - start));
  }

  try {
    const tandem::control::Params params = tandem::config::params_from_yaml(yaml, "fuzz", sets);
    check_round_trip(params);
  } catch (const ConfigError&) {
    // The documented way to reject an input.
  } catch (const std::exception& e) {
    tandem::fuzz::violated("params_from_yaml threw " + tandem::fuzz::demangle(typeid(e)) +
                           " instead of ConfigError: " + e.what());
  } catch (...) {
    tandem::fuzz::violated("params_from_yaml threw a non-std exception");
  }
  return 0;
}
