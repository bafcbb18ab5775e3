// Closed-loop acceptance of the whole chain in process (the same stages the services run),
// with the default parameters (paper Table I and the errata defaults).
#include <gtest/gtest.h>

#include <cmath>

#include "tandem/chain/simulate.hpp"
#include "tandem/config/deployment.hpp"

using namespace tandem;
using control::Vec3;

namespace {

control::Scenario hover_scenario(double duration_s) {
  control::Scenario s;
  s.name = "hover";
  s.duration_s = duration_s;
  s.takeoff = {1.5, 4.0};
  return s;
}

control::Scenario push_scenario(const Vec3& force, double duration_s = 25.0) {
  control::Scenario s = hover_scenario(duration_s);
  s.name = "push";
  s.forces.push_back({6.0, 2.0, force});
  return s;
}

struct Columns {
  explicit Columns(const chain::FlightLog& log) : log(log) {}
  int index(const std::string& name) const {
    for (size_t i = 0; i < log.columns().size(); ++i) if (log.columns()[i] == name) return int(i);
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  const chain::FlightLog& log;
};

double position_error(const std::vector<double>& row, const Columns& c) {
  return std::hypot(row[c.index("x_ref_m")] - row[c.index("x_m")], row[c.index("y_ref_m")] - row[c.index("y_m")],
                    row[c.index("z_ref_m")] - row[c.index("z_m")]);
}

}  // namespace

TEST(ClosedLoop, HoverHoldsWithinOneCentimetre) {
  const control::Params params;
  const auto log = chain::simulate(params, hover_scenario(20.0));
  const Columns c(log);
  double worst = 0.0;
  for (const auto& row : log.rows()) {
    if (row[c.index("t_s")] < 6.0) continue;   // take-off ends at 4 s; the slow pole settles
    const Vec3 p(row[c.index("x_m")], row[c.index("y_m")], row[c.index("z_m")]);
    worst = std::max(worst, (p - Vec3(0, 0, 1.5)).norm());
  }
  EXPECT_LT(worst, 0.01);
  EXPECT_FALSE(log.summary().diverged);
  EXPECT_NEAR(log.summary().final_position_m[2], 1.5, 0.01);
}

class PushTest : public ::testing::TestWithParam<int> {};

TEST_P(PushTest, FourNewtonsForTwoSecondsEndsAtImpulseOverDamping) {
  const int axis = GetParam();
  Vec3 force = Vec3::Zero();
  force(axis) = 4.0;
  const control::Params params;
  const auto log = chain::simulate(params, push_scenario(force));
  const Columns c(log);
  const double expected = 8.0 / params.control.admittance.virtual_damping_nspm(axis);
  EXPECT_NEAR(log.summary().final_position_m[axis], expected, 0.01);
  EXPECT_NEAR(log.summary().force_impulse_ns[axis], 8.0, 1e-9);
  double worst = 0.0;
  for (const auto& row : log.rows()) {
    if (row[c.index("t_s")] >= 4.0) worst = std::max(worst, position_error(row, c));
  }
  EXPECT_LT(worst, 0.10);
  EXPECT_LT(log.summary().max_position_error_m, 0.10);
}

INSTANTIATE_TEST_SUITE_P(AlongXAndY, PushTest, ::testing::Values(0, 1));

TEST(ClosedLoop, PayloadHeavierThanModelGivesAnalyticSteadyErrorWithoutAdaptation) {
  control::Params params;
  params.plant.vehicle.payload_mass_kg = 0.9;   // the controller still believes 0.45 kg
  params.control.position.adaptation_enabled = false;
  const auto log = chain::simulate(params, hover_scenario(30.0));
  const double m = params.plant.vehicle.total_mass_kg();
  const double m_hat = params.controller_model.total_mass_kg();
  const double g = params.plant.vehicle.gravity_mps2;
  const double kp3 = params.control.position.kp.z();
  const double kv3 = params.control.position.kv_initial.z();
  const double analytic = g * (m / m_hat - 1.0) / (kp3 * kv3 - 1.0);
  const double error = 1.5 - log.summary().final_position_m[2];
  EXPECT_NEAR(error, analytic, 0.02 * analytic);

  params.control.position.adaptation_enabled = true;
  const auto adapted = chain::simulate(params, hover_scenario(30.0));
  const double adapted_error = 1.5 - adapted.summary().final_position_m[2];
  EXPECT_LT(std::abs(adapted_error), 0.9 * std::abs(error));
  EXPECT_GT(adapted.summary().kv_final[2], kv3);
}

TEST(ClosedLoop, RunsAreDeterministic) {
  const control::Params params;
  const auto a = chain::simulate(params, push_scenario(Vec3(3, -2, 0), 12.0));
  const auto b = chain::simulate(params, push_scenario(Vec3(3, -2, 0), 12.0));
  ASSERT_EQ(a.rows().size(), b.rows().size());
  for (size_t i = 0; i < a.rows().size(); ++i) ASSERT_EQ(a.rows()[i], b.rows()[i]) << "row " << i;
}

TEST(ClosedLoop, LandsSoftlyAfterAPushMission) {
  control::Scenario s = hover_scenario(22.0);
  s.forces = {{5.0, 1.0, Vec3(0, 0, 3.0)}, {8.0, 2.0, Vec3(4, 0, 0)}, {12.0, 2.0, Vec3(0, 4, 0)}};
  s.landing = control::LandingSpec{16.0, 4.0};
  const control::Params params;
  const auto log = chain::simulate(params, s);
  ASSERT_TRUE(log.summary().touchdown_speed_mps.has_value()) << "never touched down";
  EXPECT_LT(*log.summary().touchdown_speed_mps, 0.5);
  EXPECT_FALSE(log.summary().crashed);
  EXPECT_NEAR(log.summary().final_position_m[2], 0.0, 1e-9);
}

TEST(SimulationOptions, TheLockstepWaitIsTheDeploymentsAndDecidesWhetherADelayedSampleIsLate) {
  // The default is the deployment's (config::Deployment, control.failsafe.lockstep_input_timeout_ms).
  EXPECT_EQ(chain::SimulationOptions{}.lockstep_input_timeout_ms, config::Deployment{}.lockstep_input_timeout_ms);
  // Every reference from 6 s (mid-push) on is 500 ms late. Its first waiting consumer, the
  // position controller, waits 2 x the lockstep wait: at 200 ms (400 ms) the samples miss
  // their steps, at 300 ms (600 ms) they make them and the flight is the fault-free one.
  const control::Params params;
  const control::Scenario scenario = push_scenario(Vec3(4.0, 0.0, 0.0), 9.0);
  chain::FaultSchedule faults;
  faults.topics.push_back({"tandem/reference",
                           [](long long step, std::uint64_t, long long) {
                             chain::SampleFate fate;
                             if (step >= 6000) fate.delay_ms = 500.0;
                             return fate;
                           },
                           {"delay:tandem/reference@6=500"}});
  const chain::FlightLog fault_free = chain::simulate(params, scenario);
  chain::SimulationOptions options;
  options.faults = &faults;
  options.lockstep_input_timeout_ms = 300.0;
  EXPECT_EQ(chain::simulate(params, scenario, options).log.rows(), fault_free.rows());
  options.lockstep_input_timeout_ms = 200.0;
  EXPECT_NE(chain::simulate(params, scenario, options).log.rows(), fault_free.rows());
}
