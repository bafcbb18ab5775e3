// The parameter schema: one Field line per key of config/default.yaml.
#include <limits>
#include <string>

#include "schema.hpp"
#include "tandem/config/config.hpp"

namespace tandem::config {

namespace c = tandem::control;
using namespace detail;

namespace {

constexpr std::size_t kUnbounded = std::numeric_limits<std::size_t>::max();

const Table<c::RotorParams>& rotor_table() {
  using R = c::RotorParams;
  static const Table<R> table{
      field("thrust_coeff_n_per_radps2", &R::thrust_coeff_n_per_radps2, number(gt(0), "N/(rad/s)^2")),
      field("moment_coeff_nm_per_radps2", &R::moment_coeff_nm_per_radps2,
            number(gt(0), "N m/(rad/s)^2")),
      field("speed_min_radps", &R::speed_min_radps, number(ge(0), "rad/s")),
      field("speed_max_radps", &R::speed_max_radps, number(gt(0), "rad/s")),
  };
  return table;
}

// The vehicle keys, shared by `plant` (laid out flat in it) and `controller_model`.
const Table<c::VehicleParams>& vehicle_table() {
  using V = c::VehicleParams;
  static const Table<V> table{
      field("gravity_mps2", &V::gravity_mps2, number(gt(0), "m/s^2")),
      field("quad_mass_kg", &V::quad_mass_kg, number(gt(0), "kg")),
      field("payload_mass_kg", &V::payload_mass_kg, number(gt(0), "kg")),
      field("payload_length_m", &V::payload_length_m, number(gt(0), "metres")),
      field("arm_length_m", &V::arm_length_m, number(gt(0), "metres")),
      field("attachment_points_m", &V::attachment_points_m,
            list(vec3(any(), "metres"), 2, kUnbounded,
                 "a list of at least 2 points [x, y, z] (metres), one per UAV")),
      field("inertia_kgm2", &V::inertia_kgm2, optional_or("derived", vec3(gt(0), "kg m^2"))),
      field("quad_inertia_kgm2", &V::quad_inertia_kgm2, vec3(gt(0), "kg m^2")),
      field("linear_drag_nspm", &V::linear_drag_nspm, number(ge(0), "N s/m")),
      field("angular_drag_nmsprad", &V::angular_drag_nmsprad, number(ge(0), "N m s/rad")),
      field("rotor", &V::rotor, section(rotor_table())),
  };
  return table;
}

const Table<c::SensorParams>& sensor_table() {
  using S = c::SensorParams;
  static const Table<S> table{
      field("force_bias_n", &S::force_bias_n,
            list(vec3(any(), "N"), 1, kUnbounded, "a list of one [x, y, z] (N) per UAV")),
      field("torque_bias_nm", &S::torque_bias_nm,
            list(vec3(any(), "N m"), 1, kUnbounded, "a list of one [x, y, z] (N m) per UAV")),
      field("force_noise_std_n", &S::force_noise_std_n, number(ge(0), "N")),
      field("torque_noise_std_nm", &S::torque_noise_std_nm, number(ge(0), "N m")),
      field("noise_seed", &S::noise_seed, unsigned_integer()),
      field("mounting_yaw_deg", &S::mounting_yaw_rad,
            list(degrees(closed(-360, 360)), 1, kUnbounded,
                 "a list of one angle in [-360, 360] (degrees) per UAV")),
  };
  return table;
}

const Table<c::LivePushParams>& live_push_table() {
  using L = c::LivePushParams;
  static const Table<L> table{
      field("enabled", &L::enabled, boolean()),
      field("max_force_n", &L::max_force_n, number(gt(0), "N")),
      field("max_hold_s", &L::max_hold_s, number(gt(0), "s")),
  };
  return table;
}

const Table<c::DartWorldParams>& dart_table() {
  using D = c::DartWorldParams;
  static const Table<D> table{
      field("substeps", &D::substeps, integer(1, 1000)),
      field("gear_height_m", &D::gear_height_m, number(gt(0), "m")),
      field("beam_stiffness_nm_per_rad", &D::beam_stiffness_nm_per_rad, keyword_or("rigid", number(gt(0), "N m/rad"))),
      field("beam_damping_nms_per_rad", &D::beam_damping_nms_per_rad, number(closed(0, 1e9), "N m s/rad")),
      field("payload_com_offset_m", &D::payload_com_offset_m, vec3(closed(-100, 100))),
  };
  return table;
}

const Table<c::PlantParams>& plant_table() {
  using P = c::PlantParams;
  static const Table<P> table = [] {
    Table<P> t{
        field("engine", &P::engine,
              enumeration<c::PlantEngine>({{"builtin", c::PlantEngine::builtin}, {"dart", c::PlantEngine::dart}})),
        field("dart", &P::dart, section(dart_table())),
        field("dynamics_model", &P::dynamics_model,
              enumeration<c::PlantModel>(
                  {{"paper", c::PlantModel::paper}, {"rigid_body", c::PlantModel::rigid_body}})),
        field("integrator_substeps", &P::integrator_substeps, integer(1, 100)),
    };
    for (Field<P>& f : lift(vehicle_table(), &P::vehicle)) t.push_back(std::move(f));
    t.push_back(field("sensors", &P::sensors, section(sensor_table())));
    t.push_back(field("live_push", &P::live_push, section(live_push_table())));
    return t;
  }();
  return table;
}

const Table<c::PositionControlParams>& position_table() {
  using P = c::PositionControlParams;
  static const Table<P> table{
      field("kp", &P::kp, vec3(gt(0))),
      field("kv_initial", &P::kv_initial, vec3(gt(0))),
      field("beta", &P::beta, vec3(gt(0))),
      field("adaptation_enabled", &P::adaptation_enabled, boolean()),
      field("adaptation_law", &P::adaptation_law,
            enumeration<c::AdaptationLaw>({{"robust", c::AdaptationLaw::robust}, {"paper", c::AdaptationLaw::paper}})),
      field("kv_max", &P::kv_max, optional_or("", vec3(gt(0)))),
      field("ep_sign", &P::ep_sign, sign()),
      field("compensation_natural_freq_radps", &P::compensation_natural_freq_radps, number(gt(0), "rad/s")),
      field("min_vertical_accel_g", &P::min_vertical_accel_g, number(left_open(0, 1), "g")),
      field("max_tilt_deg", &P::max_tilt_rad, degrees(open(0, 90))),
      field("yaw_des_deg", &P::yaw_des_rad, degrees(closed(-180, 180))),
  };
  return table;
}

const Table<c::CommandFilterParams>& command_filter_table() {
  using F = c::CommandFilterParams;
  static const Table<F> table{
      field("natural_freq_radps", &F::natural_freq_radps, number(gt(0), "rad/s")),
      field("damping_ratio", &F::damping_ratio, number(gt(0))),
      field("max_rate_radps", &F::max_rate_radps, number(ge(0), "rad/s")),
      field("accel_authority_fraction", &F::accel_authority_fraction, number(closed(0, 1))),
  };
  return table;
}

const Table<c::AttitudeControlParams>& attitude_table() {
  using A = c::AttitudeControlParams;
  static const Table<A> table{
      field("zeta", &A::zeta, vec3(gt(0))),
      field("epsilon", &A::epsilon, number(ge(1))),
      field("gamma", &A::gamma, number(gt(0))),
      field("kappa1", &A::kappa1, number(gt(0))),
      field("kappa2", &A::kappa2, number(gt(0))),
      field("boundary_layer_radps", &A::boundary_layer_radps, number(ge(0), "rad/s")),
      field("saturation_aware", &A::saturation_aware, boolean()),
  };
  return table;
}

const Table<c::AdmittanceParams>& admittance_table() {
  using A = c::AdmittanceParams;
  static const Table<A> table{
      field("virtual_mass_kg", &A::virtual_mass_kg, vec3(gt(0), "kg")),
      field("virtual_damping_nspm", &A::virtual_damping_nspm, vec3(ge(0), "N s/m")),
      field("virtual_stiffness_npm", &A::virtual_stiffness_npm, vec3(ge(0), "N/m")),
      field("force_threshold_n", &A::force_threshold_n, number(ge(0), "N")),
      field("force_lowpass_time_constant_s", &A::force_lowpass_time_constant_s,
            number(ge(0), "s")),
  };
  return table;
}

const Table<c::AllocationParams>& allocation_table() {
  using A = c::AllocationParams;
  static const Table<A> table{
      // The size (4 per UAV) is a cross-field check: N may change after this key is read.
      field("sigma", &A::sigma,
            optional_or("default", list(number(gt(0)), 1, kUnbounded,
                                        "a list of 4 numbers > 0 per UAV"))),
      field("thrust_cap_fraction", &A::thrust_cap_fraction, number(left_open(0, 1))),
  };
  return table;
}

const Table<c::BridgeParams>& bridge_table() {
  using B = c::BridgeParams;
  static const Table<B> table{
      field("tare_duration_s", &B::tare_duration_s, number(ge(0), "s")),
      field("lowpass_time_constant_s", &B::lowpass_time_constant_s, number(ge(0), "s")),
  };
  return table;
}

const Table<c::FailsafeParams>& failsafe_table() {
  using F = c::FailsafeParams;
  static const Table<F> table{
      field("stale_after_periods", &F::stale_after_periods, integer(1, 1000)),
      field("realtime_min_stale_ms", &F::realtime_min_stale_ms, number(closed(0, 60000), "ms")),
      field("handback_fresh_inputs", &F::handback_fresh_inputs, integer(1, 100000)),
      field("emergency_hold_s", &F::emergency_hold_s, number(ge(0), "s")),
      field("emergency_descent_speed_mps", &F::emergency_descent_speed_mps, number(left_open(0, 0.5), "m/s")),
      field("state_loss_hold_s", &F::state_loss_hold_s, number(ge(0), "s")),
      field("state_loss_ramp_s", &F::state_loss_ramp_s, number(gt(0), "s")),
      field("handback_blend_steps", &F::handback_blend_steps, integer(1, 100000)),
      field("flap_latch_s", &F::flap_latch_s, number(closed(0, 3600), "s")),
      field("stop_time_constant_s", &F::stop_time_constant_s, number(left_open(0, 10), "s")),
      field("watchdog_max_tilt_deg", &F::watchdog_max_tilt_deg, number(left_open(0, 90), "deg")),
      field("watchdog_max_body_rate_radps", &F::watchdog_max_body_rate_radps, number(gt(0), "rad/s")),
  };
  return table;
}

const Table<StandbyParams>& standby_table() {
  using S = StandbyParams;
  static const Table<S> table{
      field("enabled", &S::enabled, boolean()),
      field("liveliness_lease_ms", &S::liveliness_lease_ms, number(closed(1, 60000), "ms")),
      field("participant_lease_ms", &S::participant_lease_ms, number(closed(0, 600000), "ms")),
      field("republish_ms", &S::republish_ms, number(closed(1, 60000), "ms")),
      field("takeover_after_ms", &S::takeover_after_ms, number(closed(0, 60000), "ms")),
      field("takeover_strength", &S::takeover_strength, integer(1, 1'000'000'000)),
  };
  return table;
}

const Table<c::ControlParams>& control_table() {
  using C = c::ControlParams;
  static const Table<C> table{
      field("rate_hz", &C::rate_hz, number(closed(10, 20000), "Hz")),
      field("position", &C::position, section(position_table())),
      field("command_filter", &C::command_filter, section(command_filter_table())),
      field("attitude", &C::attitude, section(attitude_table())),
      field("admittance", &C::admittance, section(admittance_table())),
      field("allocation", &C::allocation, section(allocation_table())),
      field("bridge", &C::bridge, section(bridge_table())),
      field("failsafe", &C::failsafe, section(failsafe_table())),
  };
  return table;
}

constexpr const char* kSameAsPlant = "same_as_plant";

Field<c::Params> plant_field() {
  Field<c::Params> f = field("plant", &c::Params::plant, section(plant_table()));
  const auto read = f.read;
  f.read = [read](const Context& ctx, const std::string& path, const YAML::Node& node,
                  c::Params& p) {
    read(ctx, path, node, p);
    if (ctx.model_follows_plant) p.controller_model = p.plant.vehicle;
  };
  return f;
}

Field<c::Params> controller_model_field() {
  const Codec<c::VehicleParams> model = section(vehicle_table());
  Field<c::Params> f;
  f.key = "controller_model";
  f.expected = std::string(kSameAsPlant) + " or " + model.expected;
  f.read = [model, expected = f.expected](const Context& ctx, const std::string& path,
                                          const YAML::Node& node, c::Params& p) {
    if (node.IsScalar() && node.Scalar() == kSameAsPlant) {
      p.controller_model = p.plant.vehicle;
    } else if (node.IsMap() || node.IsNull()) {
      // Overlays the current model: in a file that is the copy of the plant, so a mapping
      // lists only the keys where the controllers' belief differs.
      p.controller_model = model.parse(ctx, path, node, p.controller_model);
    } else {
      fail_value(ctx, path, node, "is not valid", expected);
    }
    ctx.record(path);
  };
  f.write = [model](const c::Params& p) { return model.emit(p.controller_model); };
  return f;
}

const Table<c::Params>& params_table() {
  // Plant before controller_model, whatever the order in the file: the model copies the plant.
  static const Table<c::Params> table{
      plant_field(),
      controller_model_field(),
      field("control", &c::Params::control, section(control_table())),
  };
  return table;
}

// control.failsafe: the failsafe rules (control::FailsafeParams) and, beside them, the
// lockstep wait of the deployment.
const Table<Settings>& failsafe_settings_table() {
  static const Table<Settings> table = [] {
    Table<Settings> t = lift_by<Settings>(failsafe_table(), [](auto& s) -> auto& { return s.params.control.failsafe; });
    const Table<Deployment> deployment{
        field("lockstep_input_timeout_ms", &Deployment::lockstep_input_timeout_ms, number(closed(0.1, 60000), "ms"))};
    for (Field<Settings>& f : lift_by<Settings>(deployment, [](auto& s) -> auto& { return s.deployment; })) t.push_back(std::move(f));
    return t;
  }();
  return table;
}

// The whole file: the control parameters and, in the same mappings, the deployment's settings
// (control.standby, control.failsafe.lockstep_input_timeout_ms: config/deployment.hpp).
const Table<Settings>& control_settings_table() {
  static const Table<Settings> table = [] {
    Table<Settings> t;
    for (Field<Settings>& f : lift_by<Settings>(control_table(), [](auto& s) -> auto& { return s.params.control; })) {
      if (f.key == "failsafe") t.push_back(nested("failsafe", failsafe_settings_table()));
      else t.push_back(std::move(f));
    }
    const Table<Deployment> deployment{field("standby", &Deployment::standby, section(standby_table()))};
    for (Field<Settings>& f : lift_by<Settings>(deployment, [](auto& s) -> auto& { return s.deployment; })) t.push_back(std::move(f));
    return t;
  }();
  return table;
}

const Table<Settings>& settings_table() {
  static const Table<Settings> table = [] {
    Table<Settings> t;
    for (Field<Settings>& f : lift_by<Settings>(params_table(), [](auto& s) -> auto& { return s.params; })) {
      if (f.key != "control") t.push_back(std::move(f));
    }
    t.push_back(nested("control", control_settings_table()));
    return t;
  }();
  return table;
}

/// The YAML form of one key of a table, for messages about loaded values.
template <class S>
std::string rendered(const Table<S>& table, const std::string& key, const S& obj) {
  for (const Field<S>& f : table)
    if (f.key == key) return render(f.write(obj));
  return "?";
}

void check_rotor(const Provenance& provenance, const std::string& prefix,
                 const c::RotorParams& rotor) {
  if (rotor.speed_min_radps < rotor.speed_max_radps) return;
  const std::string min_key = prefix + ".rotor.speed_min_radps";
  const std::string max_key = prefix + ".rotor.speed_max_radps";
  fail_value_text(provenance.latest({min_key, max_key}), min_key,
                  format_number(rotor.speed_min_radps),
                  "is not below " + max_key + " (" + format_number(rotor.speed_max_radps) + ")",
                  "a number < " + format_number(rotor.speed_max_radps) + " (rad/s)");
}

/// Checks that relate keys to each other, after every overlay.
void check_cross_fields(const c::Params& p, const Provenance& provenance) {
  const std::string points_key = "plant.attachment_points_m";
  const std::size_t n = p.plant.vehicle.attachment_points_m.size();
  const std::string n_text = std::to_string(n);

  const auto per_uav = [&](const std::string& key, std::size_t size, const std::string& value,
                           std::size_t per) {
    if (size == n * per) return;
    fail_value_text(provenance.latest({key, points_key}), key, value,
                    "has " + std::to_string(size) + " elements but " + points_key + " has " +
                        n_text,
                    per == 1 ? "one entry per UAV (" + n_text + " elements)"
                             : std::to_string(per) + " numbers per UAV (" +
                                   std::to_string(per * n) + " elements)");
  };
  const c::SensorParams& s = p.plant.sensors;
  per_uav("plant.sensors.force_bias_n", s.force_bias_n.size(),
          rendered(sensor_table(), "force_bias_n", s), 1);
  per_uav("plant.sensors.torque_bias_nm", s.torque_bias_nm.size(),
          rendered(sensor_table(), "torque_bias_nm", s), 1);
  per_uav("plant.sensors.mounting_yaw_deg", s.mounting_yaw_rad.size(),
          rendered(sensor_table(), "mounting_yaw_deg", s), 1);
  per_uav("controller_model.attachment_points_m",
          p.controller_model.attachment_points_m.size(),
          rendered(vehicle_table(), "attachment_points_m", p.controller_model), 1);
  if (p.control.allocation.sigma)
    per_uav("control.allocation.sigma", p.control.allocation.sigma->size(),
            rendered(allocation_table(), "sigma", p.control.allocation), 4);

  check_rotor(provenance, "plant", p.plant.vehicle.rotor);
  check_rotor(provenance, "controller_model", p.controller_model.rotor);

  const c::PositionControlParams& pos = p.control.position;
  if (pos.kv_max && ((pos.kv_max->array() < pos.kv_initial.array()).any())) {
    const std::string key = "control.position.kv_max";
    fail_value_text(provenance.latest({key, "control.position.kv_initial"}), key,
                    rendered(position_table(), "kv_max", pos),
                    "is below control.position.kv_initial " +
                        rendered(position_table(), "kv_initial", pos),
                    "null or a list of 3 numbers, each >= its kv_initial");
  }
}

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

/// {a: {b: {c: value}}} for the segments a, b, c.
YAML::Node nest(const std::vector<std::string>& segments, std::size_t i, const YAML::Node& value) {
  if (i == segments.size()) return value;
  YAML::Node map(YAML::NodeType::Map);
  map[segments[i]] = nest(segments, i + 1, value);
  return map;
}

void apply_set(const std::string& item, Provenance& provenance, Settings& p) {
  const std::string source = "--set";
  const std::string form = "expected dotted.key=value, e.g. plant.payload_mass_kg=0.9";
  const auto eq = item.find('=');
  if (eq == std::string::npos)
    fail(source, "", source + ": item '" + item + "' has no '=': " + form);
  const std::string key = trim(item.substr(0, eq));
  const std::string value_text = item.substr(eq + 1);

  std::vector<std::string> segments;
  std::size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    segments.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const std::string& segment : segments)
    if (segment.empty())
      fail(source, key, source + ": item '" + item + "' has an empty key segment: " + form);

  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::ParserException& e) {
    fail(source, key,
         source + ": key '" + key + "': value '" + value_text + "' is not valid YAML (" + e.msg +
             "): expected a YAML value");
  }
  const Context ctx{source, &provenance, false};
  overlay(ctx, "", nest(segments, 0, value), settings_table(), p);
}

Settings load(const YAML::Node* root, const std::string& source,
              const std::vector<std::string>& sets) {
  Provenance provenance;
  Settings s;
  s.params.controller_model = s.params.plant.vehicle;
  if (root != nullptr) {
    const Context ctx{source, &provenance, true};
    overlay(ctx, "", *root, settings_table(), s);
  }
  for (const std::string& item : sets) apply_set(item, provenance, s);
  check_cross_fields(s.params, provenance);
  return s;
}

}  // namespace

Settings load_settings(const std::optional<std::filesystem::path>& file,
                       const std::vector<std::string>& sets) {
  if (!file) return load(nullptr, "", sets);
  const YAML::Node root = load_yaml_file(*file);
  return load(&root, file->string(), sets);
}

Settings settings_from_yaml(std::string_view yaml_text, std::string_view source,
                            const std::vector<std::string>& sets) {
  const std::string name(source);
  const YAML::Node root = parse_yaml(yaml_text, name);
  return load(&root, name, sets);
}

c::Params load_params(const std::optional<std::filesystem::path>& file,
                      const std::vector<std::string>& sets) {
  return load_settings(file, sets).params;
}

c::Params params_from_yaml(std::string_view yaml_text, std::string_view source,
                           const std::vector<std::string>& sets) {
  return settings_from_yaml(yaml_text, source, sets).params;
}

std::string params_to_yaml(const c::Params& params) {
  return "# Tandem parameters, every key written out (layout: config/default.yaml)\n" +
         emit(dump(params_table(), params));
}

std::string settings_to_yaml(const Settings& settings) {
  return "# Tandem parameters and deployment settings, every key written out (layout: config/default.yaml)\n" +
         emit(dump(settings_table(), settings));
}

}  // namespace tandem::config
