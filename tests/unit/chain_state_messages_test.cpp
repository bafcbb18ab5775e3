// A stage's state message carries its whole state: a twin stage restored from the message
// continues bit for bit like the stage that published it. This is what a restarted admittance
// (from its last tandem/reference) and a restarted or standby position controller (from
// tandem/position_ctrl_state) rely on, and it fails the day a state member is added to the
// control library without its field in the IDL and its line in the mapping (common/chain).
// Checked through the whole paper mission: ground, take-off, the pushes, landing, landed.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "tandem/chain/field_map.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

namespace {

/// Every field of a message, as bytes, in IDL order (nested structs field by field).
template <class T>
void append_bytes(const T& value, std::vector<unsigned char>& out) {
  if constexpr (requires { value.visit([](const char*, const auto&) {}); }) {
    value.visit([&](const char*, const auto& field) { append_bytes(field, out); });
  } else {
    const auto* p = reinterpret_cast<const unsigned char*>(&value);
    out.insert(out.end(), p, p + sizeof(value));
  }
}

template <class Msg>
std::vector<unsigned char> bytes_of(const Msg& m) {
  std::vector<unsigned char> out;
  append_bytes(m, out);
  return out;
}

// The compile-time coverage check of a field map can fail: two of three fields are not all.
struct ThreeFields {
  static constexpr std::size_t kFieldCount = 3;
  double a = 0.0, b = 0.0, c = 0.0;
};
struct TwoValues {
  double a = 0.0, b = 0.0;
};
using TwoOfThree = decltype(chain::fields::map<ThreeFields>(
    chain::fields::bind(&ThreeFields::a, [](auto& v) -> auto& { return v.a; }),
    chain::fields::bind(&ThreeFields::b, [](auto& v) -> auto& { return v.b; })));
static_assert(!chain::fields::covers_all<ThreeFields, TwoOfThree>(0));
static_assert(chain::fields::covers_all<ThreeFields, TwoOfThree>(1));

constexpr long long kTwinSteps = 300;   // how long each twin runs beside the original

struct Chain {
  control::Params params;
  control::Scenario scenario = config::load_scenario(std::string(TANDEM_SOURCE_DIR) + "/scenarios/paper-mission.yaml");
  chain::PlantStage plant{params, scenario};
  chain::ForceBridgeStage bridge{params};
  chain::AdmittanceStage admittance{params, scenario};
  chain::PositionStage position{params};
  chain::AttitudeStage attitude{params};
  chain::AllocatorStage allocator{params};
  std::vector<chain::AgentStage> agents;
  Chain() {
    for (int id = 1; id <= params.controller_model.uav_count(); ++id) agents.emplace_back(params, id);
  }
  long long steps() const { return static_cast<long long>(scenario.duration_s * params.control.rate_hz); }
};

}  // namespace

TEST(StateMessages, TwinsRestoredFromTheMessagesContinueBitForBitThroughThePaperMission) {
  Chain c;
  const long long steps = c.steps();
  const long long every = static_cast<long long>(2.5 * c.params.control.rate_hz);
  std::unique_ptr<chain::AdmittanceStage> admittance_twin;
  std::unique_ptr<chain::PositionStage> position_twin;
  long long twin_left = 0;
  msg::Reference last_reference;
  std::set<int> phases_checked;
  int checkpoints = 0;
  long long compared = 0;
  for (long long k = 0; k < steps; ++k) {
    if (k > 0 && k % every == 0) {
      // Restart both from what their originals published after step k - 1.
      admittance_twin = std::make_unique<chain::AdmittanceStage>(c.params, c.scenario);
      admittance_twin->restore(last_reference);
      position_twin = std::make_unique<chain::PositionStage>(c.params);
      position_twin->restore(c.position.published_state(k - 1));
      twin_left = kTwinSteps;
      ++checkpoints;
    }
    const msg::PlantState state = c.plant.state_message();
    const msg::HumanWrench wrench = c.bridge.step(c.plant.sensor_messages(state), state);
    const msg::Reference reference = c.admittance.step(wrench);
    const msg::AttitudeSetpoint setpoint = c.position.step(reference, state);
    if (twin_left > 0) {
      const msg::Reference twin_reference = admittance_twin->step(wrench);
      ASSERT_EQ(bytes_of(twin_reference), bytes_of(reference)) << "admittance twin differs at step " << k;
      const msg::AttitudeSetpoint twin_setpoint = position_twin->step(reference, state);
      ASSERT_EQ(bytes_of(twin_setpoint), bytes_of(setpoint)) << "position twin differs at step " << k;
      ASSERT_EQ(bytes_of(position_twin->published_state(k)), bytes_of(c.position.published_state(k))) << "step " << k;
      phases_checked.insert(reference.phase);
      ++compared;
      --twin_left;
    }
    last_reference = reference;
    const msg::WrenchCmd wrench_cmd = c.attitude.step(setpoint, state);
    std::vector<msg::RotorCmd> commands;
    for (const msg::Allocation& a : c.allocator.step(wrench_cmd)) commands.push_back(c.agents[a.uav_id - 1].step(a));
    c.plant.apply(commands);
  }
  EXPECT_GE(checkpoints, 10);
  EXPECT_EQ(compared, checkpoints * kTwinSteps);
  // Every phase of the mission had a twin: the state that matters differs between them.
  for (const msg::MissionPhase phase : {msg::MissionPhase::takeoff, msg::MissionPhase::interactive,
                                        msg::MissionPhase::landing, msg::MissionPhase::landed}) {
    EXPECT_TRUE(phases_checked.count(static_cast<int>(phase))) << msg::to_string(phase);
  }
}

TEST(FieldMap, OneListServesBothDirections) {
  const auto map = chain::fields::map<ThreeFields>(chain::fields::bind(&ThreeFields::a, [](auto& v) -> auto& { return v.a; }),
                                                   chain::fields::bind(&ThreeFields::c, [](auto& v) -> auto& { return v.b; }));
  ThreeFields m;
  map.to_message(TwoValues{1.5, -2.25}, m);
  EXPECT_EQ(m.a, 1.5);
  EXPECT_EQ(m.b, 0.0);   // not in the map
  EXPECT_EQ(m.c, -2.25);
  TwoValues back;
  map.from_message(m, back);
  EXPECT_EQ(back.a, 1.5);
  EXPECT_EQ(back.b, -2.25);
}

TEST(StateMessages, AReferenceThatLosesAStateFieldMakesTheTwinDiverge) {
  // The check above can fail: a twin restored from a reference with one field of the
  // generator's state lost (the filtered force, as if the mapping forgot it) does not continue
  // like the original during a push.
  Chain c;
  const long long push_step = static_cast<long long>(c.scenario.forces.front().start_s * c.params.control.rate_hz) + 500;
  msg::Reference last;
  for (long long k = 0; k <= push_step; ++k) {
    const msg::PlantState state = c.plant.state_message();
    const msg::HumanWrench wrench = c.bridge.step(c.plant.sensor_messages(state), state);
    last = c.admittance.step(wrench);
    const msg::WrenchCmd wrench_cmd = c.attitude.step(c.position.step(last, state), state);
    std::vector<msg::RotorCmd> commands;
    for (const msg::Allocation& a : c.allocator.step(wrench_cmd)) commands.push_back(c.agents[a.uav_id - 1].step(a));
    c.plant.apply(commands);
  }
  ASSERT_NE(last.filtered_force_n, (std::array<double, 3>{0.0, 0.0, 0.0})) << "no push going on at step " << push_step;
  msg::Reference lossy = last;
  lossy.filtered_force_n = {0.0, 0.0, 0.0};
  chain::AdmittanceStage twin(c.params, c.scenario);
  twin.restore(lossy);
  const msg::PlantState state = c.plant.state_message();
  const msg::HumanWrench wrench = c.bridge.step(c.plant.sensor_messages(state), state);
  EXPECT_NE(bytes_of(twin.step(wrench)), bytes_of(c.admittance.step(wrench)));
}
