// Parameter loading: defaults, overlays, --set, model mismatch, every rejection, round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "tandem/config/config.hpp"

namespace {

namespace c = tandem::control;
namespace fs = std::filesystem;
using tandem::config::ConfigError;
using tandem::config::load_params;
using tandem::config::params_from_yaml;
using tandem::config::params_to_yaml;

const fs::path kDefaultYaml = fs::path(TANDEM_SOURCE_DIR) / "config" / "default.yaml";

void expect_vec3_eq(const c::Vec3& a, const c::Vec3& b, const std::string& what) {
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a[i], b[i]) << what << "[" << i << "]";
}

void expect_vec3_list_eq(const std::vector<c::Vec3>& a, const std::vector<c::Vec3>& b,
                         const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) expect_vec3_eq(a[i], b[i], what);
}

void expect_optional_vec3_eq(const std::optional<c::Vec3>& a, const std::optional<c::Vec3>& b,
                             const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (a) expect_vec3_eq(*a, *b, what);
}

void expect_vehicle_eq(const c::VehicleParams& a, const c::VehicleParams& b,
                       const std::string& who) {
  EXPECT_EQ(a.gravity_mps2, b.gravity_mps2) << who;
  EXPECT_EQ(a.quad_mass_kg, b.quad_mass_kg) << who;
  EXPECT_EQ(a.payload_mass_kg, b.payload_mass_kg) << who;
  EXPECT_EQ(a.payload_length_m, b.payload_length_m) << who;
  EXPECT_EQ(a.arm_length_m, b.arm_length_m) << who;
  expect_vec3_list_eq(a.attachment_points_m, b.attachment_points_m, who + ".attachment_points_m");
  expect_optional_vec3_eq(a.inertia_kgm2, b.inertia_kgm2, who + ".inertia_kgm2");
  expect_vec3_eq(a.quad_inertia_kgm2, b.quad_inertia_kgm2, who + ".quad_inertia_kgm2");
  EXPECT_EQ(a.linear_drag_nspm, b.linear_drag_nspm) << who;
  EXPECT_EQ(a.angular_drag_nmsprad, b.angular_drag_nmsprad) << who;
  EXPECT_EQ(a.rotor.thrust_coeff_n_per_radps2, b.rotor.thrust_coeff_n_per_radps2) << who;
  EXPECT_EQ(a.rotor.moment_coeff_nm_per_radps2, b.rotor.moment_coeff_nm_per_radps2) << who;
  EXPECT_EQ(a.rotor.speed_min_radps, b.rotor.speed_min_radps) << who;
  EXPECT_EQ(a.rotor.speed_max_radps, b.rotor.speed_max_radps) << who;
}

void expect_params_eq(const c::Params& a, const c::Params& b) {
  EXPECT_EQ(a.plant.dynamics_model, b.plant.dynamics_model);
  EXPECT_EQ(a.plant.integrator_substeps, b.plant.integrator_substeps);
  expect_vehicle_eq(a.plant.vehicle, b.plant.vehicle, "plant");
  const c::SensorParams& sa = a.plant.sensors;
  const c::SensorParams& sb = b.plant.sensors;
  expect_vec3_list_eq(sa.force_bias_n, sb.force_bias_n, "force_bias_n");
  expect_vec3_list_eq(sa.torque_bias_nm, sb.torque_bias_nm, "torque_bias_nm");
  EXPECT_EQ(sa.force_noise_std_n, sb.force_noise_std_n);
  EXPECT_EQ(sa.torque_noise_std_nm, sb.torque_noise_std_nm);
  EXPECT_EQ(sa.noise_seed, sb.noise_seed);
  EXPECT_EQ(sa.mounting_yaw_rad, sb.mounting_yaw_rad);

  expect_vehicle_eq(a.controller_model, b.controller_model, "controller_model");

  const c::ControlParams& ca = a.control;
  const c::ControlParams& cb = b.control;
  EXPECT_EQ(ca.rate_hz, cb.rate_hz);
  expect_vec3_eq(ca.position.kp, cb.position.kp, "kp");
  expect_vec3_eq(ca.position.kv_initial, cb.position.kv_initial, "kv_initial");
  expect_vec3_eq(ca.position.beta, cb.position.beta, "beta");
  EXPECT_EQ(ca.position.adaptation_enabled, cb.position.adaptation_enabled);
  expect_optional_vec3_eq(ca.position.kv_max, cb.position.kv_max, "kv_max");
  EXPECT_EQ(ca.position.ep_sign, cb.position.ep_sign);
  EXPECT_EQ(ca.position.min_vertical_accel_g, cb.position.min_vertical_accel_g);
  EXPECT_EQ(ca.position.max_tilt_rad, cb.position.max_tilt_rad);
  EXPECT_EQ(ca.position.yaw_des_rad, cb.position.yaw_des_rad);
  EXPECT_EQ(ca.command_filter.natural_freq_radps, cb.command_filter.natural_freq_radps);
  EXPECT_EQ(ca.command_filter.damping_ratio, cb.command_filter.damping_ratio);
  expect_vec3_eq(ca.attitude.zeta, cb.attitude.zeta, "zeta");
  EXPECT_EQ(ca.attitude.epsilon, cb.attitude.epsilon);
  EXPECT_EQ(ca.attitude.gamma, cb.attitude.gamma);
  EXPECT_EQ(ca.attitude.kappa1, cb.attitude.kappa1);
  EXPECT_EQ(ca.attitude.kappa2, cb.attitude.kappa2);
  EXPECT_EQ(ca.attitude.boundary_layer_radps, cb.attitude.boundary_layer_radps);
  expect_vec3_eq(ca.admittance.virtual_mass_kg, cb.admittance.virtual_mass_kg, "M");
  expect_vec3_eq(ca.admittance.virtual_damping_nspm, cb.admittance.virtual_damping_nspm, "C");
  expect_vec3_eq(ca.admittance.virtual_stiffness_npm, cb.admittance.virtual_stiffness_npm, "K");
  EXPECT_EQ(ca.admittance.force_threshold_n, cb.admittance.force_threshold_n);
  EXPECT_EQ(ca.admittance.force_lowpass_time_constant_s,
            cb.admittance.force_lowpass_time_constant_s);
  EXPECT_EQ(ca.allocation.sigma, cb.allocation.sigma);
  EXPECT_EQ(ca.allocation.thrust_cap_fraction, cb.allocation.thrust_cap_fraction);
  EXPECT_EQ(ca.bridge.tare_duration_s, cb.bridge.tare_duration_s);
  EXPECT_EQ(ca.bridge.lowpass_time_constant_s, cb.bridge.lowpass_time_constant_s);
  EXPECT_EQ(ca.failsafe.stale_after_periods, cb.failsafe.stale_after_periods);
  EXPECT_EQ(ca.failsafe.realtime_min_stale_ms, cb.failsafe.realtime_min_stale_ms);
  EXPECT_EQ(ca.failsafe.handback_fresh_inputs, cb.failsafe.handback_fresh_inputs);
  EXPECT_EQ(ca.failsafe.emergency_hold_s, cb.failsafe.emergency_hold_s);
  EXPECT_EQ(ca.failsafe.emergency_descent_speed_mps, cb.failsafe.emergency_descent_speed_mps);
  EXPECT_EQ(ca.failsafe.state_loss_hold_s, cb.failsafe.state_loss_hold_s);
  EXPECT_EQ(ca.failsafe.state_loss_ramp_s, cb.failsafe.state_loss_ramp_s);
  EXPECT_EQ(ca.failsafe.handback_blend_steps, cb.failsafe.handback_blend_steps);
}

/// Runs `load`, expects a ConfigError whose message contains every one of `parts`.
ConfigError expect_error(const std::function<void()>& load, const std::vector<std::string>& parts) {
  try {
    load();
  } catch (const ConfigError& e) {
    for (const std::string& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message: " << e.what() << "\nlacks: " << part;
    return e;
  }
  ADD_FAILURE() << "no ConfigError; expected one containing " << parts.front();
  return ConfigError("", "", "");
}

ConfigError expect_file_error(const std::string& yaml, const std::vector<std::string>& parts) {
  return expect_error([&] { params_from_yaml(yaml, "cfg.yaml"); }, parts);
}

ConfigError expect_set_error(const std::vector<std::string>& sets,
                             const std::vector<std::string>& parts) {
  return expect_error([&] { load_params(std::nullopt, sets); }, parts);
}

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "tandem_config_params_test";
  fs::create_directories(dir);
  const fs::path file = dir / name;
  std::ofstream(file) << text;
  return file;
}

/// Every dotted key path of a YAML tree (mappings only; lists are leaves).
void collect_keys(const YAML::Node& node, const std::string& prefix, std::set<std::string>& out) {
  if (!node.IsMap()) return;
  for (const auto& entry : node) {
    const std::string key = prefix.empty() ? entry.first.Scalar()
                                           : prefix + "." + entry.first.Scalar();
    out.insert(key);
    collect_keys(entry.second, key, out);
  }
}

const std::vector<std::string> kThreeUavs{
    "plant.attachment_points_m=[[0,1,0],[0,0,0],[0,-1,0]]",
    "controller_model.attachment_points_m=[[0,1,0],[0,0,0],[0,-1,0]]",
    "plant.sensors.force_bias_n=[[0,0,0],[0,0,0],[0,0,0]]",
    "plant.sensors.torque_bias_nm=[[0,0,0],[0,0,0],[0,0,0]]",
    "plant.sensors.mounting_yaw_deg=[0, 90, 180]",
};

std::vector<std::string> three_uavs_except(const std::string& prefix) {
  std::vector<std::string> sets;
  for (const std::string& s : kThreeUavs)
    if (s.rfind(prefix, 0) != 0) sets.push_back(s);
  return sets;
}

// ---- defaults and overlays ---------------------------------------------------------------

TEST(ConfigParams, DefaultYamlLoadsToExactlyTheStructDefaults) {
  expect_params_eq(load_params(kDefaultYaml, {}), c::Params{});
}

TEST(ConfigParams, NoFileGivesTheStructDefaults) {
  expect_params_eq(load_params(std::nullopt, {}), c::Params{});
}

TEST(ConfigParams, DefaultYamlWritesOutEveryKey) {
  std::set<std::string> in_default;
  collect_keys(YAML::LoadFile(kDefaultYaml.string()), "", in_default);
  std::set<std::string> in_schema;
  collect_keys(YAML::Load(tandem::config::settings_to_yaml(tandem::config::Settings{})), "", in_schema);
  // default.yaml writes controller_model as same_as_plant; the dump writes its keys out.
  std::erase_if(in_schema, [](const std::string& k) { return k.rfind("controller_model.", 0) == 0; });
  EXPECT_EQ(in_default, in_schema);
}

TEST(ConfigParams, EmptyFileAndEmptySectionsKeepDefaults) {
  expect_params_eq(params_from_yaml("", "empty.yaml"), c::Params{});
  expect_params_eq(params_from_yaml("plant:\ncontrol:\n  position:\n", "empty.yaml"), c::Params{});
}

TEST(ConfigParams, FileIsAnOverlayOnTheDefaults) {
  const c::Params p = params_from_yaml(
      "plant:\n  payload_mass_kg: 0.6\n  rotor: {speed_max_radps: 1100}\n"
      "control:\n  position: {kp: [1, 2, 3]}\n",
      "overlay.yaml");
  EXPECT_EQ(p.plant.vehicle.payload_mass_kg, 0.6);
  EXPECT_EQ(p.plant.vehicle.rotor.speed_max_radps, 1100.0);
  EXPECT_EQ(p.plant.vehicle.rotor.speed_min_radps, 100.0);  // sibling keeps its default
  expect_vec3_eq(p.control.position.kp, c::Vec3(1, 2, 3), "kp");
  expect_vec3_eq(p.control.position.beta, c::Vec3(0.4, 0.4, 0.4), "beta");
  EXPECT_EQ(p.plant.vehicle.quad_mass_kg, 1.4);
  // same_as_plant (the default) follows the file's plant.
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.6);
  EXPECT_EQ(p.controller_model.rotor.speed_max_radps, 1100.0);
}

TEST(ConfigParams, SetChangesThePlantOnlyAndLeavesTheModel) {
  const c::Params p = load_params(kDefaultYaml, {"plant.payload_mass_kg=0.9"});
  EXPECT_EQ(p.plant.vehicle.payload_mass_kg, 0.9);
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.45);
}

TEST(ConfigParams, SetOnTheModelChangesTheModelOnly) {
  const c::Params p = load_params(kDefaultYaml, {"controller_model.payload_mass_kg=0.5"});
  EXPECT_EQ(p.plant.vehicle.payload_mass_kg, 0.45);
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.5);
}

TEST(ConfigParams, ModelCopiesThePlantAsGivenInTheFileBeforeSet) {
  const c::Params p = params_from_yaml("plant: {payload_mass_kg: 0.7}\n", "f.yaml",
                                       {"plant.payload_mass_kg=0.9"});
  EXPECT_EQ(p.plant.vehicle.payload_mass_kg, 0.9);
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.7);
}

TEST(ConfigParams, ModelMappingOverlaysTheCopyOfThePlant) {
  // controller_model comes first in the file: the plant is still read first.
  const c::Params p = params_from_yaml(
      "controller_model: {payload_mass_kg: 0.5}\nplant: {quad_mass_kg: 1.5}\n", "f.yaml");
  EXPECT_EQ(p.plant.vehicle.quad_mass_kg, 1.5);
  EXPECT_EQ(p.plant.vehicle.payload_mass_kg, 0.45);
  EXPECT_EQ(p.controller_model.quad_mass_kg, 1.5);
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.5);
}

TEST(ConfigParams, SetSameAsPlantCopiesThePlantAtThatPoint) {
  const c::Params p = load_params(
      std::nullopt, {"plant.payload_mass_kg=0.9", "controller_model=same_as_plant",
                     "plant.quad_mass_kg=1.6"});
  EXPECT_EQ(p.controller_model.payload_mass_kg, 0.9);
  EXPECT_EQ(p.controller_model.quad_mass_kg, 1.4);
  EXPECT_EQ(p.plant.vehicle.quad_mass_kg, 1.6);
}

TEST(ConfigParams, SetsApplyInOrder) {
  const c::Params p = load_params(std::nullopt, {"control.rate_hz=500", "control.rate_hz=250"});
  EXPECT_EQ(p.control.rate_hz, 250.0);
}

TEST(ConfigParams, ListSetChangesTheNumberOfUavs) {
  const c::Params p = load_params(kDefaultYaml, kThreeUavs);
  ASSERT_EQ(p.plant.vehicle.uav_count(), 3);
  ASSERT_EQ(p.controller_model.uav_count(), 3);
  expect_vec3_eq(p.plant.vehicle.attachment_points_m[1], c::Vec3(0, 0, 0), "rho_2");
  expect_vec3_eq(p.plant.vehicle.attachment_points_m[2], c::Vec3(0, -1, 0), "rho_3");
  ASSERT_EQ(p.plant.sensors.mounting_yaw_rad.size(), 3u);
  EXPECT_DOUBLE_EQ(p.plant.sensors.mounting_yaw_rad[1], c::kPi / 2);
}

TEST(ConfigParams, SetAcceptsEveryValueForm) {
  const c::Params p = load_params(
      std::nullopt,
      {"plant.dynamics_model=rigid_body", "plant.integrator_substeps=4",
       "plant.inertia_kgm2=derived", "plant.sensors.noise_seed=18446744073709551615",
       "control.position.kv_max=[5, 5, 5]", "control.position.adaptation_enabled=false",
       "control.position.ep_sign=+1", "control.position.max_tilt_deg=30",
       "control.allocation.sigma=[1, 2, 3, 4, 5, 6, 7, 8]",
       "control.admittance={virtual_stiffness_npm: [1, 1, 1]}", " control.rate_hz = 2e3"});
  EXPECT_EQ(p.plant.dynamics_model, c::PlantModel::rigid_body);
  EXPECT_EQ(p.plant.integrator_substeps, 4);
  EXPECT_FALSE(p.plant.vehicle.inertia_kgm2.has_value());
  EXPECT_TRUE(p.controller_model.inertia_kgm2.has_value());  // model untouched
  EXPECT_EQ(p.plant.sensors.noise_seed, 18446744073709551615ull);
  expect_optional_vec3_eq(p.control.position.kv_max, c::Vec3(5, 5, 5), "kv_max");
  EXPECT_FALSE(p.control.position.adaptation_enabled);
  EXPECT_EQ(p.control.position.ep_sign, 1.0);
  EXPECT_EQ(p.control.position.max_tilt_rad, 30.0 * c::kPi / 180.0);
  ASSERT_TRUE(p.control.allocation.sigma.has_value());
  EXPECT_EQ(*p.control.allocation.sigma, (std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8}));
  expect_vec3_eq(p.control.admittance.virtual_stiffness_npm, c::Vec3(1, 1, 1), "K");
  expect_vec3_eq(p.control.admittance.virtual_mass_kg, c::Vec3(0.95, 0.95, 0.95), "M");
  EXPECT_EQ(p.control.rate_hz, 2000.0);
}

TEST(ConfigParams, KvMaxNullAndSigmaDefaultResetToUnset) {
  const c::Params p = load_params(std::nullopt, {"control.position.kv_max=[5, 5, 5]",
                                                 "control.position.kv_max=null",
                                                 "control.allocation.sigma=[1,1,1,1,1,1,1,1]",
                                                 "control.allocation.sigma=default"});
  EXPECT_FALSE(p.control.position.kv_max.has_value());
  EXPECT_FALSE(p.control.allocation.sigma.has_value());
}

// ---- rejections: unknown keys ------------------------------------------------------------

TEST(ConfigParams, UnknownKeyAtEveryLevelOfAFileIsRejected) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"plnt: {}\n", "plnt"},
      {"plant: {quad_mas_kg: 1}\n", "plant.quad_mas_kg"},
      {"plant: {rotor: {kf: 1}}\n", "plant.rotor.kf"},
      {"plant: {sensors: {bias: 1}}\n", "plant.sensors.bias"},
      {"controller_model: {sensors: {}}\n", "controller_model.sensors"},
      {"controller_model: {dynamics_model: paper}\n", "controller_model.dynamics_model"},
      {"controller_model: {integrator_substeps: 2}\n", "controller_model.integrator_substeps"},
      {"controller_model: {rotor: {x: 1}}\n", "controller_model.rotor.x"},
      {"control: {rate: 1}\n", "control.rate"},
      {"control: {position: {kd: 1}}\n", "control.position.kd"},
      {"control: {command_filter: {wn: 1}}\n", "control.command_filter.wn"},
      {"control: {attitude: {eps: 1}}\n", "control.attitude.eps"},
      {"control: {admittance: {mass: 1}}\n", "control.admittance.mass"},
      {"control: {allocation: {cap: 1}}\n", "control.allocation.cap"},
      {"control: {bridge: {tare: 1}}\n", "control.bridge.tare"},
      {"control: {standby: {lease: 1}}\n", "control.standby.lease"},
  };
  for (const auto& [yaml, key] : cases) {
    const ConfigError e = expect_file_error(yaml, {"cfg.yaml: unknown key '" + key + "'",
                                                   ": expected one of "});
    EXPECT_EQ(e.key(), key);
    EXPECT_EQ(e.source(), "cfg.yaml");
  }
}

TEST(ConfigParams, UnknownKeyMessageListsTheAllowedKeys) {
  const ConfigError e = expect_file_error("plant: {rotor: {kf: 1}}\n", {});
  EXPECT_STREQ(e.what(),
               "cfg.yaml: unknown key 'plant.rotor.kf': expected one of thrust_coeff_n_per_radps2, "
               "moment_coeff_nm_per_radps2, speed_min_radps, speed_max_radps");
}

TEST(ConfigParams, UnknownKeyInSetIsRejected) {
  expect_set_error({"plant.foo=1"}, {"--set: unknown key 'plant.foo'"});
  expect_set_error({"control.nope.x=1"}, {"--set: unknown key 'control.nope'"});
  expect_set_error({"controller_model.sensors.noise_seed=2"},
                   {"--set: unknown key 'controller_model.sensors'"});
  expect_set_error({"plant.attachment_points_m[0]=[0,0,0]"},
                   {"unknown key 'plant.attachment_points_m[0]'"});
}

TEST(ConfigParams, DuplicateKeyIsRejected) {
  expect_file_error("plant:\n  quad_mass_kg: 1\n  quad_mass_kg: 2\n",
                    {"cfg.yaml: duplicate key 'plant.quad_mass_kg'"});
}

// ---- rejections: types, finiteness, ranges, enums, sizes -----------------------------------

TEST(ConfigParams, WrongTypeIsRejected) {
  EXPECT_STREQ(expect_file_error("plant: {arm_length_m: abc}\n", {}).what(),
               "cfg.yaml: key 'plant.arm_length_m': value 'abc' is not a number: expected a "
               "number > 0 (metres)");
  expect_file_error("plant: {arm_length_m: '0.2'}\n",
                    {"key 'plant.arm_length_m': value '0.2' is not a number"});
  expect_file_error("plant: {arm_length_m: [0.2]}\n",
                    {"key 'plant.arm_length_m': value [0.2] is not a number"});
  expect_file_error("plant: {arm_length_m: }\n",
                    {"key 'plant.arm_length_m': value null is not a number"});
  expect_file_error("plant: {integrator_substeps: 2.5}\n",
                    {"key 'plant.integrator_substeps': value 2.5 is not an integer",
                     "expected an integer in 1..100"});
  expect_file_error("plant: {integrator_substeps: two}\n",
                    {"key 'plant.integrator_substeps': value 'two' is not a number"});
  expect_file_error("plant: {sensors: {noise_seed: 1.5}}\n",
                    {"key 'plant.sensors.noise_seed': value 1.5 is not an integer"});
  expect_file_error("control: {position: {adaptation_enabled: yes}}\n",
                    {"key 'control.position.adaptation_enabled': value 'yes' is not a boolean",
                     "expected true or false"});
  expect_file_error("control: {position: {kp: 18}}\n",
                    {"key 'control.position.kp': value 18 is not a list",
                     "expected a list of 3 numbers > 0"});
  expect_file_error("control: {position: {kp: [1, x, 3]}}\n",
                    {"key 'control.position.kp[1]': value 'x' is not a number"});
  expect_file_error("plant: 3\n", {"key 'plant': value 3 is not a mapping",
                                   "expected a mapping with keys engine, dart, dynamics_model"});
  expect_file_error("[1, 2]\n", {"cfg.yaml: top level: value [1, 2] is not a mapping"});
  expect_file_error("control: {rate_hz: {a: 1}}\n",
                    {"key 'control.rate_hz': value {a: 1} is not a number"});
  expect_set_error({"plant.gravity_mps2=abc"},
                   {"--set: key 'plant.gravity_mps2': value 'abc' is not a number"});
}

TEST(ConfigParams, NonFiniteIsRejected) {
  for (const std::string v : {".nan", ".inf", "-.inf", ".NaN", "+.Inf"}) {
    expect_file_error("plant: {arm_length_m: " + v + "}\n",
                      {"cfg.yaml: key 'plant.arm_length_m': value " + v + " is not finite",
                       "expected a number > 0 (metres)"});
  }
  expect_file_error("control: {position: {kp: [18, .nan, 18]}}\n",
                    {"key 'control.position.kp[1]': value .nan is not finite"});
  expect_set_error({"plant.sensors.force_bias_n=[[0,0,.inf],[0,0,0]]"},
                   {"--set: key 'plant.sensors.force_bias_n[0][2]': value .inf is not finite"});
  expect_set_error({"control.position.max_tilt_deg=.nan"},
                   {"key 'control.position.max_tilt_deg': value .nan is not finite"});
}

TEST(ConfigParams, OutOfRangeIsRejected) {
  EXPECT_STREQ(expect_file_error("plant: {arm_length_m: -0.2}\n", {}).what(),
               "cfg.yaml: key 'plant.arm_length_m': value -0.2 is out of range: expected a "
               "number > 0 (metres)");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"plant.integrator_substeps=0", "an integer in 1..100"},
      {"plant.integrator_substeps=101", "an integer in 1..100"},
      {"plant.gravity_mps2=0", "a number > 0 (m/s^2)"},
      {"plant.quad_mass_kg=-1", "a number > 0 (kg)"},
      {"plant.payload_mass_kg=0", "a number > 0 (kg)"},
      {"plant.payload_length_m=0", "a number > 0 (metres)"},
      {"plant.linear_drag_nspm=-0.001", "a number >= 0 (N s/m)"},
      {"plant.angular_drag_nmsprad=-1", "a number >= 0 (N m s/rad)"},
      {"plant.inertia_kgm2=[1, 0, 1]", "a number > 0 (kg m^2)"},
      {"plant.quad_inertia_kgm2=[1, 1, -1]", "a number > 0 (kg m^2)"},
      {"plant.rotor.thrust_coeff_n_per_radps2=0", "a number > 0"},
      {"plant.rotor.speed_min_radps=-1", "a number >= 0 (rad/s)"},
      {"plant.sensors.force_noise_std_n=-1", "a number >= 0 (N)"},
      {"plant.sensors.noise_seed=-1", "an integer in 0..18446744073709551615"},
      {"plant.sensors.mounting_yaw_deg=[0, 400]", "a number in [-360, 360] (degrees)"},
      {"controller_model.quad_mass_kg=0", "a number > 0 (kg)"},
      {"control.rate_hz=5", "a number in [10, 20000] (Hz)"},
      {"control.rate_hz=20001", "a number in [10, 20000] (Hz)"},
      {"control.position.kp=[18, 0, 18]", "a number > 0"},
      {"control.position.kv_initial=[0, 2, 2]", "a number > 0"},
      {"control.position.beta=[0.4, 0.4, -0.4]", "a number > 0"},
      {"control.position.kv_max=[5, 0, 5]", "a number > 0"},
      {"control.position.ep_sign=0.5", "-1 or +1"},
      {"control.position.min_vertical_accel_g=0", "a number in (0, 1] (g)"},
      {"control.position.max_tilt_deg=90", "a number in (0, 90) (degrees)"},
      {"control.position.max_tilt_deg=0", "a number in (0, 90) (degrees)"},
      {"control.position.yaw_des_deg=181", "a number in [-180, 180] (degrees)"},
      {"control.command_filter.natural_freq_radps=0", "a number > 0 (rad/s)"},
      {"control.command_filter.damping_ratio=0", "a number > 0"},
      {"control.attitude.zeta=[22, -30, 22]", "a number > 0"},
      {"control.attitude.epsilon=0.5", "a number >= 1"},
      {"control.attitude.gamma=0", "a number > 0"},
      {"control.attitude.kappa1=0", "a number > 0"},
      {"control.attitude.kappa2=-55", "a number > 0"},
      {"control.attitude.boundary_layer_radps=-0.1", "a number >= 0 (rad/s)"},
      {"control.admittance.virtual_mass_kg=[0.95, 0, 0.95]", "a number > 0 (kg)"},
      {"control.admittance.virtual_damping_nspm=[-1, 1, 1]", "a number >= 0 (N s/m)"},
      {"control.admittance.virtual_stiffness_npm=[0, 0, -1]", "a number >= 0 (N/m)"},
      {"control.admittance.force_threshold_n=-1", "a number >= 0 (N)"},
      {"control.admittance.force_lowpass_time_constant_s=-0.3", "a number >= 0 (s)"},
      {"control.allocation.sigma=[1, 1, 1, 0, 1, 1, 1, 1]", "a number > 0"},
      {"control.allocation.thrust_cap_fraction=0", "a number in (0, 1]"},
      {"control.allocation.thrust_cap_fraction=1.5", "a number in (0, 1]"},
      {"control.bridge.tare_duration_s=-0.1", "a number >= 0 (s)"},
      {"control.bridge.lowpass_time_constant_s=-1", "a number >= 0 (s)"},
      {"control.failsafe.emergency_descent_speed_mps=0.8", "a number in (0, 0.5] (m/s)"},
      {"control.failsafe.stale_after_periods=0", "an integer in 1..1000"},
  };
  for (const auto& [set, expected] : cases) {
    const std::string key = set.substr(0, set.find('='));
    const std::string value = set.substr(set.find('=') + 1);
    // A list reports the offending element; its key starts with the list's key.
    const ConfigError e =
        expect_set_error({set}, {"--set: key '" + key, "is out of range: expected " + expected});
    EXPECT_EQ(e.key().rfind(key, 0), 0u) << e.what();
    if (value.front() != '[') {
      EXPECT_NE(std::string(e.what()).find("value " + value + " "), std::string::npos) << e.what();
    }
  }
}

TEST(ConfigParams, BoundaryValuesAreAccepted) {
  const c::Params p = load_params(
      std::nullopt, {"control.rate_hz=10", "control.attitude.epsilon=1",
                     "control.attitude.boundary_layer_radps=0",
                     "control.allocation.thrust_cap_fraction=1",
                     "control.position.min_vertical_accel_g=1", "plant.integrator_substeps=100",
                     "plant.linear_drag_nspm=0", "plant.rotor.speed_min_radps=0"});
  EXPECT_EQ(p.control.rate_hz, 10.0);
  EXPECT_EQ(p.control.attitude.epsilon, 1.0);
  EXPECT_EQ(p.plant.integrator_substeps, 100);
}

TEST(ConfigParams, BadEnumIsRejected) {
  EXPECT_STREQ(expect_file_error("plant: {dynamics_model: foo}\n", {}).what(),
               "cfg.yaml: key 'plant.dynamics_model': value 'foo' is not a valid choice: "
               "expected paper or rigid_body");
  expect_set_error({"plant.inertia_kgm2=derivd"},
                   {"key 'plant.inertia_kgm2': value 'derivd' is not valid",
                    "expected derived or a list of 3 numbers > 0 (kg m^2)"});
  expect_set_error({"control.allocation.sigma=defualt"},
                   {"key 'control.allocation.sigma': value 'defualt' is not valid",
                    "expected default or a list of 4 numbers > 0 per UAV"});
  expect_set_error({"control.position.kv_max=none"},
                   {"key 'control.position.kv_max': value 'none' is not valid",
                    "expected null or a list of 3 numbers > 0"});
  expect_file_error("controller_model: same_as_plnt\n",
                    {"key 'controller_model': value 'same_as_plnt' is not valid",
                     "expected same_as_plant or a mapping with keys gravity_mps2"});
}

TEST(ConfigParams, WrongListSizeIsRejected) {
  EXPECT_STREQ(expect_set_error({"control.position.kp=[1, 2]"}, {}).what(),
               "--set: key 'control.position.kp': value [1, 2] has 2 elements: expected a list "
               "of 3 numbers > 0");
  expect_set_error({"plant.attachment_points_m=[[0, 1, 0]]"},
                   {"key 'plant.attachment_points_m': value [[0, 1, 0]] has 1 elements",
                    "expected a list of at least 2 points [x, y, z] (metres)"});
  expect_set_error({"plant.attachment_points_m=[[0, 1, 0], [0, -1]]"},
                   {"key 'plant.attachment_points_m[1]': value [0, -1] has 2 elements"});
  expect_set_error({"control.admittance.virtual_mass_kg=[1, 1, 1, 1]"},
                   {"key 'control.admittance.virtual_mass_kg': value [1, 1, 1, 1] has 4 elements"});
  expect_file_error("plant: {sensors: {force_bias_n: []}}\n",
                    {"key 'plant.sensors.force_bias_n': value [] has 0 elements"});
}

// ---- rejections: cross-field ---------------------------------------------------------------

TEST(ConfigParams, SensorListsMustHaveOneEntryPerUav) {
  for (const std::string key : {"plant.sensors.force_bias_n", "plant.sensors.torque_bias_nm",
                                "plant.sensors.mounting_yaw_deg"}) {
    const ConfigError e = expect_set_error(
        three_uavs_except(key),
        {"--set: key '" + key + "'", "has 2 elements but plant.attachment_points_m has 3",
         "expected one entry per UAV (3 elements)"});
    EXPECT_EQ(e.key(), key);
  }
}

TEST(ConfigParams, SensorListSizeMismatchInAFileNamesTheFile) {
  expect_file_error("plant:\n  sensors:\n    mounting_yaw_deg: [0, 90, 180]\n",
                    {"cfg.yaml: key 'plant.sensors.mounting_yaw_deg': value [0, 90, 180] has 3 "
                     "elements but plant.attachment_points_m has 2"});
}

TEST(ConfigParams, ControllerModelMustHaveThePlantsUavCount) {
  // The model was copied before --set, so changing only the plant's N is a mismatch.
  expect_set_error(three_uavs_except("controller_model"),
                   {"--set: key 'controller_model.attachment_points_m'",
                    "has 2 elements but plant.attachment_points_m has 3"});
}

TEST(ConfigParams, SigmaMustHaveFourEntriesPerUav) {
  expect_set_error({"control.allocation.sigma=[1, 1, 1, 1]"},
                   {"--set: key 'control.allocation.sigma': value [1, 1, 1, 1] has 4 elements "
                    "but plant.attachment_points_m has 2",
                    "expected 4 numbers per UAV (8 elements)"});
}

TEST(ConfigParams, RotorSpeedMinMustBeBelowMax) {
  expect_set_error({"plant.rotor.speed_min_radps=1000"},
                   {"--set: key 'plant.rotor.speed_min_radps': value 1000 is not below "
                    "plant.rotor.speed_max_radps (1000)"});
  expect_file_error("controller_model: {rotor: {speed_max_radps: 50}}\n",
                    {"cfg.yaml: key 'controller_model.rotor.speed_min_radps': value 100 is not "
                     "below controller_model.rotor.speed_max_radps (50)"});
}

TEST(ConfigParams, KvMaxMustNotBeBelowKvInitial) {
  expect_set_error({"control.position.kv_max=[3, 1, 3]"},
                   {"--set: key 'control.position.kv_max': value [3, 1, 3] is below "
                    "control.position.kv_initial [2, 2, 2]"});
}

TEST(ConfigParams, CrossFieldErrorNamesTheSourceThatCausedIt) {
  const fs::path file = write_temp("three.yaml",
                                   "plant:\n  attachment_points_m: [[0,1,0],[0,0,0],[0,-1,0]]\n"
                                   "  sensors:\n    force_bias_n: [[0,0,0],[0,0,0],[0,0,0]]\n"
                                   "    torque_bias_nm: [[0,0,0],[0,0,0],[0,0,0]]\n"
                                   "    mounting_yaw_deg: [0, 0, 0]\n");
  EXPECT_EQ(load_params(file, {}).plant.vehicle.uav_count(), 3);
  const ConfigError e = expect_error(
      [&] { load_params(file, {"plant.sensors.mounting_yaw_deg=[0, 0]"}); },
      {"--set: key 'plant.sensors.mounting_yaw_deg'", "has 2 elements but"});
  EXPECT_EQ(e.source(), "--set");
  expect_error(
      [&] { load_params(file, {"control.allocation.sigma=[1,1,1,1,1,1,1,1]"}); },
      {"--set: key 'control.allocation.sigma'", "has 8 elements but", "(12 elements)"});
}

// ---- rejections: malformed --set and files ---------------------------------------------------

TEST(ConfigParams, MalformedSetIsRejected) {
  EXPECT_STREQ(expect_set_error({"plant.arm_length_m"}, {}).what(),
               "--set: item 'plant.arm_length_m' has no '=': expected dotted.key=value, e.g. "
               "plant.payload_mass_kg=0.9");
  expect_set_error({"=1"}, {"--set: item '=1' has an empty key segment"});
  expect_set_error({"plant..arm_length_m=1"},
                   {"--set: item 'plant..arm_length_m=1' has an empty key segment"});
  expect_set_error({"control.position.kp=[1, 2"},
                   {"--set: key 'control.position.kp': value '[1, 2' is not valid YAML"});
  expect_set_error({"plant.arm_length_m="},
                   {"--set: key 'plant.arm_length_m': value null is not a number"});
}

TEST(ConfigParams, FileErrorsNameThePath) {
  const fs::path missing = fs::temp_directory_path() / "tandem_no_such_dir" / "p.yaml";
  expect_error([&] { load_params(missing, {}); }, {missing.string() + ": cannot open file"});
  const fs::path bad = write_temp("bad.yaml", "plant: {arm_length_m: [1, 2\n");
  expect_error([&] { load_params(bad, {}); }, {bad.string() + ": invalid YAML at line"});
  const fs::path range = write_temp("range.yaml", "plant:\n  arm_length_m: -0.2\n");
  const ConfigError e = expect_error([&] { load_params(range, {}); }, {});
  EXPECT_EQ(std::string(e.what()), range.string() +
                                       ": key 'plant.arm_length_m': value -0.2 is out of range: "
                                       "expected a number > 0 (metres)");
  EXPECT_EQ(e.source(), range.string());
  EXPECT_EQ(e.key(), "plant.arm_length_m");
}

// ---- round trip ------------------------------------------------------------------------------

// ---- the deployment's settings: same file and keys, not in control::Params ---------------

TEST(ConfigSettings, StandbyKeysLoadIntoTheDeploymentNotTheControlParameters) {
  const tandem::config::Settings s = tandem::config::settings_from_yaml(
      "control:\n  rate_hz: 500\n  standby: {enabled: true, liveliness_lease_ms: 33}\n", "cfg.yaml",
      {"control.standby.takeover_strength=777"});
  EXPECT_TRUE(s.deployment.standby.enabled);
  EXPECT_EQ(s.deployment.standby.liveliness_lease_ms, 33.0);
  EXPECT_EQ(s.deployment.standby.takeover_strength, 777);
  EXPECT_EQ(s.deployment.standby.republish_ms, tandem::config::StandbyParams{}.republish_ms);   // a sibling keeps its default
  EXPECT_EQ(s.params.control.rate_hz, 500.0);   // the same mapping's control keys still reach the parameters
  // load_params validates the deployment keys as well, and leaves them out.
  expect_set_error({"control.standby.liveliness_lease_ms=0"}, {"--set: key 'control.standby.liveliness_lease_ms': value 0"});
  expect_file_error("control: {standby: {enabled: maybe}}\n", {"cfg.yaml: key 'control.standby.enabled'"});
}

TEST(ConfigSettings, TheLockstepWaitLoadsIntoTheDeploymentBesideTheFailsafeRules) {
  // One mapping, control.failsafe, feeds two structs: the rules (control::FailsafeParams) and
  // the deployment's lockstep wait.
  const tandem::config::Settings s = tandem::config::settings_from_yaml(
      "control:\n  failsafe: {lockstep_input_timeout_ms: 1500, stale_after_periods: 7}\n", "cfg.yaml");
  EXPECT_EQ(s.deployment.lockstep_input_timeout_ms, 1500.0);
  EXPECT_EQ(s.params.control.failsafe.stale_after_periods, 7);
  EXPECT_EQ(s.params.control.failsafe.handback_fresh_inputs, c::FailsafeParams{}.handback_fresh_inputs);
  EXPECT_EQ(tandem::config::settings_from_yaml("control: {}\n", "cfg.yaml").deployment.lockstep_input_timeout_ms,
            tandem::config::Deployment{}.lockstep_input_timeout_ms);
  expect_set_error({"control.failsafe.lockstep_input_timeout_ms=0"},
                   {"--set: key 'control.failsafe.lockstep_input_timeout_ms': value 0"});
  expect_file_error("control: {failsafe: {lockstep_input_timeout_ms: soon}}\n",
                    {"cfg.yaml: key 'control.failsafe.lockstep_input_timeout_ms'"});
  expect_file_error("control: {failsafe: {lockstep_timeout_ms: 5}}\n", {"cfg.yaml: unknown key 'control.failsafe.lockstep_timeout_ms'"});
  // The control parameters' own dump has no deployment keys; the settings' dump has both.
  EXPECT_FALSE(YAML::Load(params_to_yaml(s.params))["control"]["failsafe"]["lockstep_input_timeout_ms"].IsDefined());
  EXPECT_EQ(YAML::Load(tandem::config::settings_to_yaml(s))["control"]["failsafe"]["lockstep_input_timeout_ms"].as<double>(),
            1500.0);
}

TEST(ConfigSettings, NonDefaultSettingsRoundTrip) {
  const tandem::config::Settings s = tandem::config::load_settings(
      kDefaultYaml, {"control.standby.enabled=true", "control.standby.participant_lease_ms=123.5",
                     "control.standby.takeover_after_ms=40", "control.failsafe.handback_blend_steps=77",
                     "control.failsafe.lockstep_input_timeout_ms=321"});
  const tandem::config::Settings back =
      tandem::config::settings_from_yaml(tandem::config::settings_to_yaml(s), "dump.yaml");
  expect_params_eq(back.params, s.params);
  EXPECT_TRUE(back.deployment.standby.enabled);
  EXPECT_EQ(back.deployment.standby.participant_lease_ms, 123.5);
  EXPECT_EQ(back.deployment.standby.takeover_after_ms, 40.0);
  EXPECT_EQ(back.params.control.failsafe.handback_blend_steps, 77);
  EXPECT_EQ(back.deployment.lockstep_input_timeout_ms, 321.0);
  // The control parameters' own dump has no deployment keys.
  EXPECT_FALSE(YAML::Load(params_to_yaml(s.params))["control"]["standby"].IsDefined());
}

TEST(ConfigParams, DefaultsRoundTrip) {
  const c::Params defaults{};
  expect_params_eq(params_from_yaml(params_to_yaml(defaults), "dump.yaml"), defaults);
}

TEST(ConfigParams, NonDefaultParamsRoundTrip) {
  std::vector<std::string> sets = kThreeUavs;
  sets.insert(sets.end(),
              {"plant.dynamics_model=rigid_body", "plant.inertia_kgm2=derived",
               "plant.payload_mass_kg=0.9", "plant.sensors.noise_seed=42",
               "plant.sensors.mounting_yaw_deg=[12.3, -45.6, 178.9]",
               "controller_model.linear_drag_nspm=0.1", "controller_model.rotor.speed_max_radps=900",
               "control.rate_hz=333.3", "control.position.kv_max=[7, 8, 9]",
               "control.position.max_tilt_deg=33.3", "control.position.yaw_des_deg=-17.77",
               "control.position.ep_sign=1", "control.position.adaptation_enabled=false",
               "control.allocation.sigma=[0.25, 9.9, 9.9, 0.1, 0.25, 9.9, 9.9, 0.1, 1, 2, 3, 4]",
               "control.attitude.gamma=0.1", "control.admittance.virtual_damping_nspm=[1e-3, 0, 2]"});
  const c::Params p = load_params(kDefaultYaml, sets);
  const std::string dumped = params_to_yaml(p);
  const c::Params back = params_from_yaml(dumped, "dump.yaml");
  expect_params_eq(back, p);
  EXPECT_EQ(params_to_yaml(back), dumped);
  EXPECT_NE(dumped.find("inertia_kgm2: derived"), std::string::npos) << dumped;
  // Angles come back as the degrees that were written, not as 17-digit conversions.
  EXPECT_NE(dumped.find("max_tilt_deg: 33.3\n"), std::string::npos) << dumped;
  EXPECT_NE(dumped.find("mounting_yaw_deg: [12.3, -45.6, 178.9]"), std::string::npos) << dumped;
}

TEST(ConfigParams, AnglesLoadedFromDegreesRoundTripExactly) {
  for (int tenth = 1; tenth < 900; tenth += 7) {
    std::ostringstream deg;
    deg << tenth / 10.0;
    const c::Params p = load_params(std::nullopt, {"control.position.max_tilt_deg=" + deg.str()});
    const c::Params back = params_from_yaml(params_to_yaml(p), "dump.yaml");
    EXPECT_EQ(back.control.position.max_tilt_rad, p.control.position.max_tilt_rad) << deg.str();
  }
}

TEST(ConfigParams, DumpWritesTheModelOutAndUnitsInKeys) {
  const std::string dumped = params_to_yaml(load_params(std::nullopt, {"plant.payload_mass_kg=0.9"}));
  const YAML::Node tree = YAML::Load(dumped);
  EXPECT_EQ(tree["plant"]["payload_mass_kg"].as<double>(), 0.9);
  EXPECT_EQ(tree["controller_model"]["payload_mass_kg"].as<double>(), 0.45);
  EXPECT_EQ(tree["control"]["position"]["max_tilt_deg"].as<double>(), 20.0);
  EXPECT_EQ(tree["plant"]["sensors"]["mounting_yaw_deg"][1].as<double>(), 180.0);
  EXPECT_EQ(tree["control"]["position"]["kv_max"][2].as<double>(), 3.0);
  EXPECT_EQ(tree["control"]["position"]["adaptation_law"].as<std::string>(), "robust");
  // The paper's laws: null is still a valid projection bound.
  const YAML::Node paper = YAML::Load(params_to_yaml(load_params(std::string(TANDEM_SOURCE_DIR) + "/config/paper-laws.yaml", {})));
  EXPECT_TRUE(paper["control"]["position"]["kv_max"].IsNull());
  EXPECT_EQ(paper["control"]["position"]["max_tilt_deg"].as<double>(), 45.0);
  EXPECT_EQ(tree["control"]["allocation"]["sigma"].as<std::string>(), "default");
}

}  // namespace
