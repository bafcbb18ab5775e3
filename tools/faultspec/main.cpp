// tandem-faultspec: parse fault specs with the bus layer's parser (bus::parse_fault_spec, the
// only implementation of the grammar of docs/fault-injection.md) and print the plan as JSON.
//
//   tandem-faultspec [--dt S] [--allow-now] SPEC...
//
// Exit 0 with {"dt_s": .., "faults": [{spec, kind, layer, target_type, target, t_s, duration_s,
// value, jitter_ms, loss_percent, canonical[, begin_step, end_step]}...]} on stdout; exit 2 on a
// bad spec or option, with the parser's message on stderr ("tandem-faultspec: fault spec 'X':
// what is wrong: expected FORM") and {"error": message, "index": i, "spec": X} on stdout.
#include "tandem/cli/parse.hpp"
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tandem/bus/faults.hpp"

namespace {

using json = nlohmann::ordered_json;
namespace bus = tandem::bus;

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json to_json(const bus::FaultSpec& s, double dt_s) {
  json j;
  j["spec"] = s.text;
  j["kind"] = std::string(bus::to_string(s.kind));
  j["layer"] = s.acts_on_bus() ? "bus" : s.acts_on_link() ? "link" : "process";
  j["target_type"] = s.acts_on_bus() ? "topic" : s.acts_on_link() ? "host" : "service";
  j["target"] = s.target;
  j["t_s"] = s.immediate ? json(nullptr) : json(s.start_s);
  j["duration_s"] = number_or_null(s.duration_s);
  switch (s.kind) {
    case bus::FaultKind::delay:
    case bus::FaultKind::netem: j["value"] = s.delay_ms; break;
    case bus::FaultKind::drop: j["value"] = s.fraction; break;
    default: j["value"] = nullptr; break;
  }
  j["jitter_ms"] = s.jitter_ms ? json(*s.jitter_ms) : json(nullptr);
  j["loss_percent"] = s.loss_percent ? json(*s.loss_percent) : json(nullptr);
  j["canonical"] = s.canonical();
  if (dt_s > 0 && !s.immediate) {
    // The control steps the spec covers, [begin_step, end_step) (end null: to the end).
    j["begin_step"] = bus::fault_first_step(s.start_s, dt_s);
    j["end_step"] = std::isfinite(s.duration_s) ? json(bus::fault_first_step(s.start_s + s.duration_s, dt_s))
                                                : json(nullptr);
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tandem-faultspec: parse fault specs with the bus layer's parser and print the plan as JSON.\n"
      "Forms: " + std::string(bus::fault_grammar()) +
      ".\nExit codes: 0 parsed, 2 a bad spec or option (the message names the spec, the wrong part and the "
      "expected form)."};
  double dt_s = 0.0;
  bool allow_now = false;
  std::vector<std::string> specs;
  std::string dt_text;
  app.add_option("--dt", dt_text, "control period in seconds: adds each spec's steps [begin_step, end_step)");
  app.add_flag("--allow-now", allow_now, "accept '@now' or no '@T' (immediately, as for 'tandem chaos')");
  app.add_option("SPEC", specs, "fault specs, one per argument")->required();
  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;
  if (!dt_text.empty()) {
    std::size_t used = 0;
    try {
      dt_s = std::stod(dt_text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != dt_text.size() || !std::isfinite(dt_s) || dt_s <= 0) {
      std::cerr << "tandem-faultspec: --dt '" << dt_text << "' is not a control period: expected a positive number of seconds\n";
      return 2;
    }
  }

  json faults = json::array();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    try {
      faults.push_back(to_json(bus::parse_fault_spec(specs[i], {.allow_now = allow_now}), dt_s));
    } catch (const bus::FaultSpecError& e) {
      std::cerr << "tandem-faultspec: " << e.what() << '\n';
      std::cout << json{{"error", e.what()}, {"index", i}, {"spec", specs[i]}}.dump() << '\n';
      return 2;
    }
  }
  json out{{"dt_s", dt_s > 0 ? json(dt_s) : json(nullptr)}, {"faults", faults}};
  std::cout << out.dump(2) << '\n';
  return 0;
}
