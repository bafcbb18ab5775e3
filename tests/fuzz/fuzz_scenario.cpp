// Fuzz target for tandem::config::scenario_from_yaml. Input: the scenario YAML text, as is.
//
// Contract: the loader returns, or throws tandem::config::ConfigError; any other exception, a
// crash, a hang or a sanitizer report is a bug. On success, scenario_to_yaml() must load back
// to the same scenario (the round trip that config.hpp promises).
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "tandem/config/config.hpp"

namespace {

using tandem::config::ConfigError;

void check_round_trip(const tandem::control::Scenario& scenario) {
  const std::string text = tandem::config::scenario_to_yaml(scenario);
  std::string again;
  try {
    again = tandem::config::scenario_to_yaml(
        tandem::config::scenario_from_yaml(text, "round-trip"));
  } catch (const ConfigError& e) {
    tandem::fuzz::violated("scenario_to_yaml output does not load back: " +
                           std::string(e.what()) + "\n---- emitted:\n" + text);
  }
  if (again != text)
    tandem::fuzz::violated("scenario round trip changed the scenario\n---- first:\n" + text +
                           "---- second:\n" + again);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view yaml(reinterpret_cast<const char*>(data), size);
  try {
    check_round_trip(tandem::config::scenario_from_yaml(yaml, "fuzz"));
  } catch (const ConfigError&) {
    // The documented way to reject an input.
  } catch (const std::exception& e) {
    tandem::fuzz::violated("scenario_from_yaml threw " + tandem::fuzz::demangle(typeid(e)) +
                           " instead of ConfigError: " + e.what());
  } catch (...) {
    tandem::fuzz::violated("scenario_from_yaml threw a non-std exception");
  }
  return 0;
}
