// The failsafes as pure state machines (chain/failsafe.hpp) and the in-process simulator that
// flies them with faults (chain::simulate with a FaultSchedule).
#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/simulate.hpp"
#include "tandem/config/config.hpp"

using namespace tandem;

namespace {
const std::string kRoot = TANDEM_SOURCE_DIR;

control::Params defaults() { return config::load_params(kRoot + "/config/default.yaml", {}); }

msg::PlantState hover_state(long long step) {
  msg::PlantState s;
  s.header.step = step;
  s.position_m = {0.0, 0.0, 1.5};
  return s;
}

msg::Allocation hover_allocation(long long step, int uav) {
  msg::Allocation a;
  a.header.step = step;
  a.uav_id = static_cast<std::uint8_t>(uav);
  a.uav_count = 2;
  a.thrust_n = 16.0;
  return a;
}
}  // namespace

// An agent flies the chain's allocation, holds the last command while one is missing, engages
// the local controller once the allocation is stale_after_periods old, and hands back with a
// blend after handback_fresh_inputs fresh ones.
TEST(AgentFailsafe, LosesAndHandsBackTheAllocation) {
  const control::Params p = defaults();
  chain::AgentFailsafe agent(p, 1, false);
  long long k = 0;
  for (; k < 20; ++k) {
    agent.saw_allocation(k);
    ASSERT_FALSE(agent.decide(hover_state(k), nullptr));
    const msg::RotorCmd c = agent.command(hover_allocation(k, 1), k);
    EXPECT_EQ(c.mode, static_cast<std::uint8_t>(chain::RotorMode::normal));
  }
  // Missing: held until stale.
  const int stale = p.control.failsafe.stale_after_periods;
  for (int i = 0; i < stale - 1; ++i, ++k) {
    ASSERT_FALSE(agent.decide(hover_state(k), nullptr)) << k;
    EXPECT_EQ(agent.hold(k).header.step, k);
  }
  const auto local = agent.decide(hover_state(k++), nullptr);
  ASSERT_TRUE(local.has_value());
  EXPECT_EQ(local->mode, static_cast<std::uint8_t>(chain::RotorMode::emergency));
  auto t = agent.transitions().take();
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(tandem::msg::to_string(t[0].to), "emergency");
  EXPECT_EQ(t[0].step, 20 + stale - 1);
  // The allocation returns: after handback_fresh_inputs fresh steps, the blend.
  int fresh = 0;
  while (agent.mode() == chain::AgentMode::emergency && fresh < 1000) {
    agent.saw_allocation(k);
    if (!agent.decide(hover_state(k), nullptr)) break;
    ++k;
    ++fresh;
  }
  EXPECT_EQ(agent.mode(), chain::AgentMode::handback);
  EXPECT_EQ(fresh, p.control.failsafe.handback_fresh_inputs - 1);
  for (int i = 0; i < p.control.failsafe.handback_blend_steps; ++i, ++k) {
    agent.saw_allocation(k);
    ASSERT_FALSE(agent.decide(hover_state(k), nullptr));
    agent.command(hover_allocation(k, 1), k);
  }
  EXPECT_EQ(agent.mode(), chain::AgentMode::normal);
}

// The agents fly one vehicle: when agent 1 loses its allocation, agent 2 (whose allocation is
// fine) joins its local controller at the next state; both anchor it at the same state (the
// first that shows a UAV off the chain), so each applies its slice of one and the same
// controller's allocation, bit for bit; once agent 1's allocation is back both hand back, and
// the local controller disengages when the whole vehicle is on the chain again.
TEST(AgentFailsafe, AgentsJoinOneLocalControllerAndHandBackTogether) {
  const control::Params p = defaults();
  std::vector<chain::AgentFailsafe> agents{chain::AgentFailsafe(p, 1, false), chain::AgentFailsafe(p, 2, false)};
  std::vector<msg::RotorCmd> applied(2);
  const auto moving_state = [&](long long k) {
    msg::PlantState s = hover_state(k);
    s.position_m[1] = 0.001 * static_cast<double>(k);   // moving along y at 1 m/s
    s.velocity_mps[1] = 1.0;
    chain::stamp_applied_modes(s, applied);              // who flew the step before
    return s;
  };
  const long long lost_from = 20, back_from = 400;
  std::optional<long long> anchor;
  std::vector<chain::EmergencyController> one{chain::EmergencyController(p, 1), chain::EmergencyController(p, 2)};
  std::vector<std::vector<chain::Transition>> events(2);
  long long compared = 0, k = 0;
  for (; k < 3000; ++k) {
    const msg::PlantState s = moving_state(k);
    if (!anchor && s.control_mode != 0) {
      anchor = k;
      for (auto& c : one) c.engage(s);
    }
    for (int i = 0; i < 2; ++i) {
      const auto u = static_cast<std::size_t>(i);
      chain::AgentFailsafe& agent = agents[u];
      const bool has = i == 1 || k < lost_from || k >= back_from;
      if (has) agent.saw_allocation(k);
      if (const auto local = agent.decide(s, nullptr)) {
        applied[u] = *local;
      } else {
        applied[u] = has ? agent.command(hover_allocation(k, i + 1), k) : agent.hold(k);
      }
      if (anchor && agent.local_slice()) {
        const msg::Allocation expected = one[u].step(s, nullptr);
        ASSERT_EQ(agent.local_slice()->thrust_n, expected.thrust_n) << "agent " << i + 1 << " step " << k;
        ASSERT_EQ(agent.local_slice()->moment_nm, expected.moment_nm) << "agent " << i + 1 << " step " << k;
        ++compared;
      }
      for (auto& t : agent.transitions().take()) events[u].push_back(t);
    }
  }
  const int stale = p.control.failsafe.stale_after_periods;
  ASSERT_FALSE(events[0].empty());
  ASSERT_FALSE(events[1].empty());
  EXPECT_EQ(tandem::msg::to_string(events[0][0].to), "emergency");
  EXPECT_EQ(events[0][0].step, lost_from + stale - 1);
  EXPECT_EQ(tandem::msg::to_string(events[1][0].to), "ready");
  EXPECT_EQ(events[1][0].step, lost_from + stale) << "joined at the next state";
  EXPECT_NE(events[1][0].reason.find("UAV 1 flies its local controller"), std::string::npos) << events[1][0].reason;
  ASSERT_TRUE(anchor.has_value());
  EXPECT_EQ(*anchor, lost_from + stale) << "the common anchor: the first state with a UAV off the chain";
  EXPECT_GT(compared, 2 * (back_from - *anchor) - 10) << "both agents ran the one controller";
  // Handed back together: each went to handback, within one step of the other, then normal.
  std::vector<long long> handback(2, -1);
  for (int i = 0; i < 2; ++i) {
    for (const auto& t : events[static_cast<std::size_t>(i)]) {
      if (tandem::msg::to_string(t.to) == "handback") handback[static_cast<std::size_t>(i)] = t.step;
    }
    EXPECT_EQ(agents[static_cast<std::size_t>(i)].mode(), chain::AgentMode::normal);
    EXPECT_FALSE(agents[static_cast<std::size_t>(i)].local_slice().has_value()) << "disengaged once all were back";
  }
  ASSERT_GE(handback[0], back_from);
  ASSERT_GE(handback[1], back_from);
  EXPECT_LE(std::abs(handback[0] - handback[1]), 1);
}

// The watchdog latches: after a loss of control the chain is not handed back.
TEST(AgentFailsafe, LossOfControlIsLatched) {
  const control::Params p = defaults();
  chain::AgentFailsafe agent(p, 2, false);
  msg::PlantState tilted = hover_state(0);
  tilted.attitude_rad = {0.6, 0.0, 0.0};   // 34 deg > 25
  agent.saw_allocation(0);
  ASSERT_TRUE(agent.decide(tilted, nullptr).has_value());
  for (long long k = 1; k < 200; ++k) {
    agent.saw_allocation(k);
    ASSERT_TRUE(agent.decide(hover_state(k), nullptr).has_value()) << k;
  }
  EXPECT_EQ(agent.mode(), chain::AgentMode::emergency);
}

// The position controller's reference coasts while the admittance is lost and is blended back.
TEST(ReferenceFailsafe, CoastsAndBlendsBack) {
  const control::Params p = defaults();
  chain::ReferenceFailsafe fs(p, false);
  msg::Reference r;
  r.velocity_mps = {0.5, 0.0, 0.0};
  for (long long k = 0; k < 10; ++k) {
    r.header.step = k;
    fs.saw_reference(k);
    const auto sel = fs.select(k, &r, &r, nullptr);
    ASSERT_TRUE(sel);
    EXPECT_EQ(sel->velocity_mps[0], 0.5);
  }
  double last_v = 0.5;
  for (long long k = 10; k < 4000; ++k) {
    const auto sel = fs.select(k, nullptr, &r, nullptr);
    ASSERT_TRUE(sel);
    if (k > 10 + p.control.failsafe.stale_after_periods) {
      EXPECT_TRUE(fs.coasting());
      EXPECT_LE(sel->velocity_mps[0], last_v + 1e-12);   // comes to rest
    }
    last_v = sel->velocity_mps[0];
  }
  EXPECT_LT(last_v, 0.01);
  const auto t = fs.transitions().take();
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(tandem::msg::to_string(t[0].to), "follow-person");
}

// In process: a killed position controller is noticed by both agents within the stale
// periods, the local controller lands, and nothing is lost from the record.
TEST(SimulateFaults, KilledPositionControllerLandsOnTheLocalController) {
  const control::Params p = defaults();
  const control::Scenario scenario = config::load_scenario(kRoot + "/scenarios/paper-mission.yaml");
  chain::FaultSchedule faults;
  faults.outages.push_back({"position-ctrl", 27000, chain::kNeverStep, false, "kill:position-ctrl@27"});
  chain::SimulationOptions options;
  options.faults = &faults;
  const chain::SimulationRun run = chain::simulate(p, scenario, options);
  const auto& s = run.log.summary();
  EXPECT_EQ(s.steps, chain::scenario_steps(p, scenario));
  EXPECT_FALSE(s.diverged);
  EXPECT_FALSE(s.crashed);
  EXPECT_LT(s.max_tilt_deg, 30.0);
  ASSERT_TRUE(s.touchdown_speed_mps.has_value());
  EXPECT_LE(*s.touchdown_speed_mps, 0.5);
  int engaged = 0;
  for (const auto& e : run.events) {
    if (tandem::msg::to_string(e.transition.to) == "emergency") {
      ++engaged;
      EXPECT_EQ(e.transition.step, 27000 + p.control.failsafe.stale_after_periods - 1) << e.service;
    }
  }
  EXPECT_EQ(engaged, 2);
  EXPECT_EQ(run.last_answered_step.at("position-ctrl"), 26999);
}

// Without faults the failsafes stay quiet and the flight is the plain chain's.
TEST(SimulateFaults, NoFaultNoTransition) {
  const control::Params p = defaults();
  const control::Scenario scenario = config::load_scenario(kRoot + "/scenarios/push-x.yaml");
  const chain::SimulationRun run = chain::simulate(p, scenario, chain::SimulationOptions{});
  EXPECT_TRUE(run.events.empty());
  EXPECT_FALSE(run.log.summary().diverged);
}
