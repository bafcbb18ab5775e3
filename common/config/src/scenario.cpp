// The scenario schema: mission profile and human force pulses.
#include <limits>
#include <string>

#include "schema.hpp"
#include "tandem/config/config.hpp"

namespace tandem::config {

namespace c = tandem::control;
using namespace detail;

namespace {

const Table<c::ForcePulse>& pulse_table() {
  using F = c::ForcePulse;
  static const Table<F> table{
      field("start_s", &F::start_s, number(ge(0), "s"), true),
      field("duration_s", &F::duration_s, number(ge(0), "s"), true),
      field("force_n", &F::force_n, vec3(any(), "N"), true),
  };
  return table;
}

const Table<c::TakeoffSpec>& takeoff_table() {
  using T = c::TakeoffSpec;
  static const Table<T> table{
      // Bounded below by the initial altitude, a cross-field check.
      field("altitude_m", &T::altitude_m, number(any(), "metres"), true),
      field("duration_s", &T::duration_s, number(gt(0), "s"), true),
  };
  return table;
}

const Table<c::LandingSpec>& landing_table() {
  using L = c::LandingSpec;
  static const Table<L> table{
      field("start_s", &L::start_s, number(ge(0), "s"), true),
      field("duration_s", &L::duration_s, number(gt(0), "s"), true),
      field("target_below_ground_m", &L::target_below_ground_m, number(ge(0), "m"), false),
  };
  return table;
}

/// The optional landing: absent or null means none.
Codec<std::optional<c::LandingSpec>> landing() {
  const Codec<c::LandingSpec> spec = section(landing_table(), true);
  Codec<std::optional<c::LandingSpec>> codec;
  codec.expected = "null or " + spec.expected;
  codec.parse = [spec](const Context& ctx, const std::string& path, const YAML::Node& node,
                       const std::optional<c::LandingSpec>&) -> std::optional<c::LandingSpec> {
    if (node.IsNull()) return std::nullopt;
    return spec.parse(ctx, path, node, c::LandingSpec{});
  };
  codec.emit = [spec](const std::optional<c::LandingSpec>& value) {
    return value ? spec.emit(*value) : YAML::Node(YAML::NodeType::Null);
  };
  return codec;
}

const Table<c::Scenario>& scenario_table() {
  using S = c::Scenario;
  static const Table<S> table{
      field("name", &S::name, text(), true),
      field("duration_s", &S::duration_s, number(gt(0), "s"), true),
      field("initial_position_m", &S::initial_position_m, vec3(any(), "metres")),
      field("takeoff", &S::takeoff, section(takeoff_table(), true), true),
      field("forces", &S::forces,
            list(section(pulse_table(), true), 0, std::numeric_limits<std::size_t>::max(),
                 "a list of {start_s, duration_s, force_n} pulses", false)),
      field("landing", &S::landing, landing()),
  };
  return table;
}

std::string seconds(double value) { return format_number(value) + " s"; }

/// Checks that relate keys to each other; every value is already finite and in its own range.
void check_cross_fields(const c::Scenario& s, const std::string& source) {
  const double end = s.duration_s;
  const double ground = s.initial_position_m.z();
  if (!(s.takeoff.altitude_m > ground))
    fail_value_text(source, "takeoff.altitude_m", format_number(s.takeoff.altitude_m),
                    "is not above the initial altitude initial_position_m[2] (" +
                        format_number(ground) + ")",
                    "a number > " + format_number(ground) + " (metres)");
  if (s.takeoff.duration_s > end)
    fail_value_text(source, "takeoff.duration_s", format_number(s.takeoff.duration_s),
                    "ends after duration_s (" + seconds(end) + ")",
                    "a number in (0, " + format_number(end) + "] (s)");
  for (std::size_t i = 0; i < s.forces.size(); ++i) {
    const c::ForcePulse& f = s.forces[i];
    const std::string path = index_path("forces", i);
    if (!(f.start_s < end))
      fail_value_text(source, path + ".start_s", format_number(f.start_s),
                      "is not before duration_s (" + seconds(end) + ")",
                      "a number in [0, " + format_number(end) + ") (s)");
    if (f.start_s + f.duration_s > end)
      fail_value_text(source, path + ".duration_s", format_number(f.duration_s),
                      "makes the pulse end at " + seconds(f.start_s + f.duration_s) +
                          ", after duration_s (" + seconds(end) + ")",
                      "a number in [0, " + format_number(end - f.start_s) + "] (s)");
  }
  if (s.landing) {
    const c::LandingSpec& l = *s.landing;
    if (l.start_s < s.takeoff.duration_s)
      fail_value_text(source, "landing.start_s", format_number(l.start_s),
                      "is before the take-off ends (" + seconds(s.takeoff.duration_s) + ")",
                      "a number >= " + format_number(s.takeoff.duration_s) + " (s)");
    if (!(l.start_s < end))
      fail_value_text(source, "landing.start_s", format_number(l.start_s),
                      "is not before duration_s (" + seconds(end) + ")",
                      "a number in [" + format_number(s.takeoff.duration_s) + ", " +
                          format_number(end) + ") (s)");
    // The run should end on the ground: a landing cut short by the end of the run is a mistake.
    if (l.start_s + l.duration_s > end)
      fail_value_text(source, "landing.duration_s", format_number(l.duration_s),
                      "makes the landing end at " + seconds(l.start_s + l.duration_s) +
                          ", after duration_s (" + seconds(end) + ")",
                      "a number in (0, " + format_number(end - l.start_s) + "] (s)");
  }
}

c::Scenario load(const YAML::Node& root, const std::string& source) {
  const Context ctx{source, nullptr, false};
  // A scenario is not an overlay: the required keys have no meaningful default.
  c::Scenario s;
  overlay(ctx, "", root, scenario_table(), s);
  check_cross_fields(s, source);
  return s;
}

}  // namespace

c::Scenario load_scenario(const std::filesystem::path& file) {
  return load(load_yaml_file(file), file.string());
}

c::Scenario scenario_from_yaml(std::string_view yaml_text, std::string_view source) {
  const std::string name(source);
  return load(parse_yaml(yaml_text, name), name);
}

std::string scenario_to_yaml(const c::Scenario& scenario) {
  return emit(dump(scenario_table(), scenario));
}

}  // namespace tandem::config
