// The fault plan parser and the decorator's logic (decisions, corruption, delivery thread),
// without DDS: the same code Reader<T>::on_sample runs per sample.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "tandem/bus/faults.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/runtime/validate.hpp"

namespace bus = tandem::bus;
namespace msg = tandem::msg;
using namespace std::chrono_literals;

namespace {

std::string rejection(const std::string& spec) {
  try {
    bus::FaultPlan::parse(spec);
  } catch (const bus::FaultSpecError& e) {
    return e.what();
  }
  return "";
}

void expect_rejected(const std::string& spec, const std::string& expected_part) {
  const std::string what = rejection(spec);
  ASSERT_FALSE(what.empty()) << "accepted: " << spec;
  EXPECT_NE(what.find("'" + spec + "'"), std::string::npos) << "the message does not name the spec: " << what;
  EXPECT_NE(what.find(expected_part), std::string::npos) << "for " << spec << ": " << what;
  EXPECT_NE(what.find("expected"), std::string::npos) << "the message does not say what was expected: " << what;
}

// A topic of its own per test: counters are per topic and process-wide.
std::shared_ptr<const bus::detail::TopicFaults> compiled(const std::string& specs, const std::string& topic, double dt,
                                                         uint64_t seed = 0) {
  auto plan = bus::FaultPlan::parse(specs);
  plan.seed = seed;
  auto faults = bus::detail::compile_topic_faults(plan, topic, dt);
  if (!faults) throw std::runtime_error("no faults for " + topic + " in " + specs);
  return faults;
}

bus::FaultCounters counters_of(const std::string& topic) { return bus::fault_counters_by_topic()[topic]; }

}  // namespace

// ------------------------------------------------------------------ parser

TEST(FaultPlanParse, EveryKindAndBothTopicForms) {
  const auto plan = bus::FaultPlan::parse(
      "delay:tandem/rotor_cmd@2=20; drop:state@1.5+0.25=0.5;corrupt:tandem/allocation@3+0.5 ; "
      "kill:agent-1@4;stop:allocator@5+1; restart:position-ctrl@6s");
  const auto& s = plan.specs();
  ASSERT_EQ(s.size(), 6u);

  EXPECT_EQ(s[0].kind, bus::FaultKind::delay);
  EXPECT_EQ(s[0].target, "tandem/rotor_cmd");
  EXPECT_DOUBLE_EQ(s[0].start_s, 2.0);
  EXPECT_DOUBLE_EQ(s[0].delay_ms, 20.0);
  EXPECT_TRUE(std::isinf(s[0].duration_s));

  EXPECT_EQ(s[1].kind, bus::FaultKind::drop);
  EXPECT_EQ(s[1].target, "tandem/state");   // short form
  EXPECT_DOUBLE_EQ(s[1].start_s, 1.5);
  EXPECT_DOUBLE_EQ(s[1].duration_s, 0.25);
  EXPECT_DOUBLE_EQ(s[1].fraction, 0.5);

  EXPECT_EQ(s[2].kind, bus::FaultKind::corrupt);
  EXPECT_EQ(s[2].target, "tandem/allocation");
  EXPECT_DOUBLE_EQ(s[2].start_s, 3.0);
  EXPECT_DOUBLE_EQ(s[2].duration_s, 0.5);

  EXPECT_EQ(s[3].kind, bus::FaultKind::kill);
  EXPECT_EQ(s[3].target, "agent-1");   // a service: not turned into a topic
  EXPECT_DOUBLE_EQ(s[3].start_s, 4.0);
  EXPECT_EQ(s[4].kind, bus::FaultKind::stop);
  EXPECT_DOUBLE_EQ(s[4].duration_s, 1.0);
  EXPECT_EQ(s[5].kind, bus::FaultKind::restart);
  EXPECT_EQ(s[5].target, "position-ctrl");
  EXPECT_FALSE(s[3].acts_on_bus());
  EXPECT_TRUE(s[2].acts_on_bus());

  EXPECT_EQ(s[1].text, "drop:state@1.5+0.25=0.5");
  EXPECT_FALSE(plan.empty());
  EXPECT_EQ(plan.for_topic("tandem/state").size(), 1u);
  EXPECT_TRUE(plan.for_topic("tandem/heartbeat").empty());
}

TEST(FaultPlanParse, RunnerKindsOnlyIsAnEmptyBusPlan) {
  EXPECT_TRUE(bus::FaultPlan::parse("kill:agent-2@1; restart:agent-2@2").empty());
  EXPECT_TRUE(bus::FaultPlan::parse("").empty());
  EXPECT_TRUE(bus::FaultPlan::parse(" ; ;").specs().empty());
}

TEST(FaultPlanParse, NumbersInEveryForm) {
  const auto plan = bus::FaultPlan::parse("drop:state@1e-1+2.5e+0=1;delay:state@0s=0.5ms;corrupt:state@0+1e3s");
  EXPECT_DOUBLE_EQ(plan.specs()[0].start_s, 0.1);
  EXPECT_DOUBLE_EQ(plan.specs()[0].duration_s, 2.5);
  EXPECT_DOUBLE_EQ(plan.specs()[0].fraction, 1.0);
  EXPECT_DOUBLE_EQ(plan.specs()[1].delay_ms, 0.5);
  EXPECT_DOUBLE_EQ(plan.specs()[2].duration_s, 1000.0);
}

TEST(FaultPlanParse, BadSpecsAreRejectedNamingTheSpec) {
  expect_rejected("delay", "no ':'");
  expect_rejected("jitter:state@1=2", "unknown kind 'jitter'");
  expect_rejected("delay:state=20", "no '@'");
  expect_rejected("delay:@1=20", "topic '' is not a valid name");
  expect_rejected("delay:tandem rotor@1=20", "not a valid name");
  expect_rejected("delay:/state@1=20", "not a valid name");
  expect_rejected("delay:state@1", "no '=MS'");
  expect_rejected("delay:state@1+2=20", "has no duration");
  expect_rejected("delay:state@1=0", "delay MS = 0 is not positive");
  expect_rejected("delay:state@1=-5", "not positive");
  expect_rejected("delay:state@1=20us", "delay MS '20us' is not a finite number");
  expect_rejected("delay:state@1s=ms", "delay MS 'ms'");
  expect_rejected("corrupt:state@1+2ms", "duration D '2ms'");
  expect_rejected("delay:state@x=20", "start time T 'x'");
  expect_rejected("delay:state@-1=20", "negative");
  expect_rejected("delay:state@inf=20", "not a finite number");
  expect_rejected("drop:state@1=0.5", "no '+D'");
  expect_rejected("drop:state@1+2", "no '=P'");
  expect_rejected("drop:state@1+2=1.5", "fraction P = 1.5 is outside [0, 1]");
  expect_rejected("drop:state@1+2=-0.1", "outside [0, 1]");
  expect_rejected("drop:state@1+0=0.5", "duration D = 0 is not positive");
  expect_rejected("drop:state@1+nan=0.5", "duration D 'nan'");
  expect_rejected("corrupt:state@1", "no '+D'");
  expect_rejected("corrupt:state@1+2=3", "unexpected '=3'");
  expect_rejected("kill:agent-1", "no '@'");
  expect_rejected("kill:agent-1@now", "start time T 'now'");
  expect_rejected("kill:agent 1@1", "service 'agent 1'");
  expect_rejected("restart:agent-1@1=2", "unexpected '=2'");
  expect_rejected("restart:agent-1@1+2", "restart takes no '+D'");
  expect_rejected("kill:agent-1@1+2", "kill takes no '+D'");
  expect_rejected("stop:agent-1@1", "no '+D'");
}

TEST(FaultPlanParse, LinkKindsAndImmediateFaults) {
  const auto netem = bus::parse_fault_spec("netem:uav-1@4s=5ms,jitter=1,loss=2%");
  EXPECT_EQ(netem.kind, bus::FaultKind::netem);
  EXPECT_TRUE(netem.acts_on_link());
  EXPECT_FALSE(netem.acts_on_bus());
  EXPECT_EQ(netem.target, "uav-1");
  EXPECT_DOUBLE_EQ(netem.delay_ms, 5.0);
  EXPECT_EQ(netem.jitter_ms, 1.0);
  EXPECT_EQ(netem.loss_percent, 2.0);
  EXPECT_EQ(netem.canonical(), "netem:uav-1@4=5,jitter=1,loss=2");
  const auto partition = bus::parse_fault_spec("partition:uav-2@3+0.5");
  EXPECT_EQ(partition.kind, bus::FaultKind::partition);
  EXPECT_DOUBLE_EQ(partition.duration_s, 0.5);
  EXPECT_TRUE(bus::FaultPlan::parse("netem:uav-1@1=5;partition:uav-1@2+1").empty());
  expect_rejected("netem:uav-1@1=0", "does nothing");
  expect_rejected("netem:uav-1@1=5,loss=101", "loss PCT = 101 is outside [0, 100]");
  expect_rejected("netem:uav-1@1=5,burst=2", "'burst=2' is not jitter=MS or loss=PCT");
  expect_rejected("netem:uav-1@1=5,jitter=1,jitter=2", "jitter given twice");
  expect_rejected("partition:uav-1@1", "no '+D'");

  const bus::FaultParseOptions now{.allow_now = true};
  EXPECT_TRUE(bus::parse_fault_spec("kill:agent-1", now).immediate);
  EXPECT_TRUE(bus::parse_fault_spec("kill:agent-1@now", now).immediate);
  const auto stop = bus::parse_fault_spec("stop:agent-1+1.5", now);
  EXPECT_TRUE(stop.immediate);
  EXPECT_DOUBLE_EQ(stop.duration_s, 1.5);
  EXPECT_EQ(stop.canonical(), "stop:agent-1@now+1.5");
  EXPECT_EQ(bus::parse_fault_spec("drop:state@1e-1+2.5e+0=0.25").canonical(), "drop:tandem/state@0.1+2.5=0.25");
  EXPECT_EQ(bus::fault_first_step(0.07, 0.01), 7);
}

TEST(FaultPlanParse, EmptySpecAndSecondBadSpecOfAList) {
  EXPECT_THROW(bus::parse_fault_spec("  "), bus::FaultSpecError);
  const std::string what = rejection("delay:state@1=20;drop:state@1+1=2");
  EXPECT_NE(what.find("'drop:state@1+1=2'"), std::string::npos) << what;
}

TEST(FaultPlanParse, FromEnvironment) {
  setenv("TANDEM_FAULTS", "corrupt:rotor_cmd@1+1; kill:agent-1@2", 1);
  setenv("TANDEM_FAULTS_SEED", "42", 1);
  auto plan = bus::FaultPlan::from_env();
  EXPECT_EQ(plan.specs().size(), 2u);
  EXPECT_EQ(plan.seed, 42u);

  setenv("TANDEM_FAULTS", "drop:state@1+1", 1);
  try {
    bus::FaultPlan::from_env();
    ADD_FAILURE() << "a bad TANDEM_FAULTS was accepted";
  } catch (const bus::FaultSpecError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("TANDEM_FAULTS: fault spec 'drop:state@1+1'", 0), 0u) << e.what();
  }

  setenv("TANDEM_FAULTS", "", 1);
  setenv("TANDEM_FAULTS_SEED", "-3", 1);
  EXPECT_THROW(bus::FaultPlan::from_env(), bus::FaultSpecError);
  unsetenv("TANDEM_FAULTS_SEED");
  unsetenv("TANDEM_FAULTS");
  plan = bus::FaultPlan::from_env();
  EXPECT_TRUE(plan.specs().empty());
  EXPECT_EQ(plan.seed, 0u);
}

TEST(FaultPlanParse, Describe) {
  const auto plan = bus::FaultPlan::parse("delay:state@1=20;drop:rotor_cmd@2+0.5=0.25;corrupt:setpoint@3+1;kill:agent-1@4");
  EXPECT_EQ(plan.describe(),
            "delay tandem/state by 20 ms from 1 s on; drop 25 % of tandem/rotor_cmd during [2, 2.5) s; "
            "corrupt tandem/setpoint during [3, 4) s; kill agent-1 at 4 s (by the runner)");
  EXPECT_EQ(bus::FaultPlan().describe(), "none");
}

TEST(FaultPlanInstall, RejectsABadControlPeriod) {
  const auto plan = bus::FaultPlan::parse("corrupt:state@1+1");
  EXPECT_THROW(bus::install_fault_plan(plan, 0.0), bus::FaultSpecError);
  EXPECT_THROW(bus::install_fault_plan(plan, -0.001), bus::FaultSpecError);
  EXPECT_THROW(bus::install_fault_plan(plan, std::nan("")), bus::FaultSpecError);
}

TEST(FaultPlanInstall, TopicsWithoutFaultsGetNone) {
  bus::install_fault_plan(bus::FaultPlan::parse("corrupt:state@1+1;kill:agent-1@1"), 0.001);
  EXPECT_NE(bus::detail::faults_for_topic("tandem/state"), nullptr);
  EXPECT_EQ(bus::detail::faults_for_topic("state"), nullptr);   // readers use full names
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/rotor_cmd"), nullptr);
  EXPECT_EQ(bus::detail::faults_for_topic("agent-1"), nullptr);
  bus::clear_fault_plan();
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/state"), nullptr);
}

TEST(FaultPlanInstall, ATopicUnderAFaultedTopicTakesItsFaults) {
  // The allocation's per-UAV slices take the faults of tandem/allocation: one decision rule
  // (seeded by tandem/allocation) and one set of counters, unless the plan names the slice.
  bus::install_fault_plan(bus::FaultPlan::parse("drop:allocation@1+1=0.5;corrupt:tandem/allocation/uav2@1+1"), 0.001);
  const auto stream = bus::detail::faults_for_topic("tandem/allocation");
  ASSERT_NE(stream, nullptr);
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/allocation/uav1"), stream);
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/allocation/uav3"), stream);
  const auto own = bus::detail::faults_for_topic("tandem/allocation/uav2");
  ASSERT_NE(own, nullptr);
  EXPECT_NE(own, stream);
  EXPECT_EQ(own->topic(), "tandem/allocation/uav2");
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/allocations"), nullptr);   // not under it
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/rotor_cmd"), nullptr);
  EXPECT_EQ(bus::detail::faults_for_topic("tandem"), nullptr);
  bus::clear_fault_plan();
  EXPECT_EQ(bus::detail::faults_for_topic("tandem/allocation/uav1"), nullptr);
}

// ------------------------------------------------------------------ windows

// k*dt in [T, T+D) decided in exact rational arithmetic: T = t_num/rate, D = d_num/rate.
struct WindowCase {
  const char* spec;
  double rate_hz;
  int64_t first, end;   // expected affected steps [first, end)
};

TEST(FaultWindows, ASampleIsAffectedIffItsTimeIsInTheWindow) {
  const WindowCase cases[] = {
      {"corrupt:w@0.01+0.005", 1000.0, 10, 15},   // decimal times that are not exact in binary
      {"corrupt:w@0.25+0.5", 100.0, 25, 75},
      {"corrupt:w@0.07+0.07", 100.0, 7, 14},      // 0.07 / 0.01 is a hair above 7 in binary
      {"corrupt:w@0.1+0.2", 1000.0, 100, 300},    // 0.1 + 0.2 is a hair above 0.3
      {"corrupt:w@1+0.5", 30.0, 30, 45},          // dt = 1/30 s: step 45 is at exactly 1.5 s, out
      {"corrupt:w@0.0105+0.001", 1000.0, 11, 12}, // between steps: first step after T
      {"corrupt:w@0+0.003", 1000.0, 0, 3},
      {"drop:w@0.7+0.3=1", 10.0, 7, 10},
  };
  for (const auto& c : cases) {
    const auto faults = compiled(c.spec, "tandem/w", 1.0 / c.rate_hz);
    for (int64_t k = 0; k < 2 * c.end + 10; ++k) {
      const auto a = faults->decide(k, 0);
      const bool expected = k >= c.first && k < c.end;
      EXPECT_EQ(a.corrupt || a.drop, expected) << c.spec << " at step " << k;
    }
  }
}

TEST(FaultWindows, DelayFromStartTimeOnLargestWins) {
  const auto faults = compiled("delay:w2@0.01=20;delay:w2@0.02=5;delay:w2@0.03=50", "tandem/w2", 0.001);
  EXPECT_EQ(faults->decide(9, 0).delay, 0ms);
  EXPECT_EQ(faults->decide(10, 0).delay, 20ms);
  EXPECT_EQ(faults->decide(25, 0).delay, 20ms);
  EXPECT_EQ(faults->decide(30, 0).delay, 50ms);
  EXPECT_EQ(faults->decide(1'000'000'000, 0).delay, 50ms);
  EXPECT_FALSE(faults->decide(30, 0).drop);
  EXPECT_FALSE(faults->decide(30, 0).corrupt);
}

// ------------------------------------------------------------------ drop statistics

TEST(FaultDrop, FractionIsWithinThreePercentAndDeterministic) {
  const auto a = compiled("drop:d@0+100=0.5", "tandem/d", 0.001, 7);
  const auto b = compiled("drop:d@0+100=0.5", "tandem/d", 0.001, 7);
  const auto other_seed = compiled("drop:d@0+100=0.5", "tandem/d", 0.001, 8);
  int dropped = 0, same = 0, differ = 0;
  for (int64_t k = 0; k < 10000; ++k) {
    const bool da = a->decide(k, 0).drop;
    dropped += da;
    EXPECT_EQ(da, b->decide(k, 0).drop) << "step " << k;
    (da == other_seed->decide(k, 0).drop ? same : differ)++;
  }
  EXPECT_NEAR(dropped / 10000.0, 0.5, 0.03);
  // Another seed gives another, independent pattern (about half the decisions differ).
  EXPECT_NEAR(differ / 10000.0, 0.5, 0.03);
}

TEST(FaultDrop, OtherFractionsAndTheEnds) {
  for (double p : {0.0, 0.1, 0.9, 1.0}) {
    const auto f = compiled("drop:p@0+100=" + std::to_string(p), "tandem/p", 0.001);
    int dropped = 0;
    for (int64_t k = 0; k < 10000; ++k) dropped += f->decide(k, 0).drop;
    EXPECT_NEAR(dropped / 10000.0, p, 0.03) << "P = " << p;
    if (p == 0.0) {
      EXPECT_EQ(dropped, 0);
    }
    if (p == 1.0) {
      EXPECT_EQ(dropped, 10000);
    }
  }
}

TEST(FaultDrop, InstancesOfAKeyedTopicAreDroppedIndependently) {
  const auto f = compiled("drop:k@0+100=0.5", "tandem/k", 0.001);
  msg::RotorCmd a, b;
  a.uav_id = 1;
  b.uav_id = 2;
  int differ = 0;
  for (int64_t k = 0; k < 10000; ++k) {
    a.header.step = b.header.step = k;
    a.header.seq = b.header.seq = static_cast<uint64_t>(k + 1);
    differ += f->decide(k, bus::sample_identity(a)).drop != f->decide(k, bus::sample_identity(b)).drop;
  }
  EXPECT_NEAR(differ / 10000.0, 0.5, 0.03);
}

// ------------------------------------------------------------------ corruption

namespace {

// Every floating-point field set to a value its unit allows, through visit(): covers every
// message type, including ones added later.
struct Realistic {
  template <class T>
  void operator()(const char* name, T& v) {
    set(name, v);
  }
  template <class T>
  void set(const char* name, T& v) {
    if constexpr (std::is_floating_point_v<T>) {
      const auto* b = tandem::runtime::detail::unit_bound(name);
      v = b ? static_cast<T>(b->min >= 0 ? 1.5 : 0.25 * b->max) : T(0.75);
    } else if constexpr (tandem::runtime::detail::is_std_array<T>::value) {
      for (auto& x : v) set(name, x);
    } else if constexpr (std::is_same_v<T, msg::Header>) {
      v.seq = 3;
      v.stamp_ns = 1'700'000'000'000'000'000;
      v.step = 1234;
    } else if constexpr (bus::detail::MutVisitable<T>) {
      v.visit(*this);
    }
  }
};

template <class T>
T realistic() {
  T sample;
  sample.visit(Realistic{});
  return sample;
}

template <class T>
void check_corruption_is_detected() {
  for (int kind = 0; kind < 4; ++kind) {
    T sample = realistic<T>();
    ASSERT_FALSE(tandem::runtime::first_out_of_bounds(sample)) << T::kTypeName << ": the realistic sample is rejected";
    const T before = sample;
    const std::size_t n = bus::corrupt_sample(sample, static_cast<bus::Corruption>(kind));
    EXPECT_EQ(sample.header, before.header) << T::kTypeName << ": the header must stay intact";
    if (n == 0) {
      // Nothing floating-point to corrupt (Heartbeat): the sample is left exactly as it was.
      EXPECT_EQ(sample, before) << T::kTypeName;
      continue;
    }
    const bool caught = tandem::runtime::first_non_finite(sample) || tandem::runtime::first_out_of_bounds(sample);
    EXPECT_TRUE(caught) << T::kTypeName << " corrupted with kind " << kind << " passes validation";
    if (kind == static_cast<int>(bus::Corruption::huge)) {
      EXPECT_FALSE(tandem::runtime::first_non_finite(sample)) << T::kTypeName << ": 1e12 is finite";
      EXPECT_TRUE(tandem::runtime::first_out_of_bounds(sample)) << T::kTypeName;
    }
  }
}

template <class Tuple, std::size_t... I>
void check_all(std::index_sequence<I...>) {
  (check_corruption_is_detected<std::tuple_element_t<I, Tuple>>(), ...);
}

}  // namespace

TEST(FaultCorrupt, EveryMessageTypeIsCaughtByValidation) {
  using All = msg::AllMessages;
  check_all<All>(std::make_index_sequence<std::tuple_size_v<All>>{});
}

TEST(FaultCorrupt, ReplacesEveryFloatingPointValueWithTheKind) {
  msg::PlantState s = realistic<msg::PlantState>();
  s.on_ground = true;
  // time_s, eight 3-vectors (the human force among them), and the held UAVs' wrench (16
  // thrusts, 16 x 3 moments).
  EXPECT_EQ(bus::corrupt_sample(s, bus::Corruption::neg_inf), 1u + 8u * 3u + 16u + 48u);
  EXPECT_EQ(s.time_s, -INFINITY);
  for (double v : s.angular_accel_radps2) EXPECT_EQ(v, -INFINITY);
  EXPECT_TRUE(s.on_ground);
  EXPECT_EQ(s.header.step, 1234);

  msg::RotorCmd r;
  r.uav_id = 3;
  r.mode = 1;
  EXPECT_EQ(bus::corrupt_sample(r, bus::Corruption::huge), 4u);
  for (double v : r.rotor_speed_radps) EXPECT_EQ(v, 1e12);
  EXPECT_EQ(r.uav_id, 3);
  EXPECT_EQ(r.mode, 1);
  EXPECT_EQ(*tandem::runtime::first_out_of_bounds(r),
            "rotor_speed_radps[0] = 1e+12 is out of bounds: expected |v| <= 10000 (rad/s)");
}

// ------------------------------------------------------------------ the stage (decorator)

namespace {

struct Received {
  std::mutex mutex;
  std::vector<msg::RotorCmd> samples;
  std::vector<std::chrono::steady_clock::time_point> at;
  std::vector<std::thread::id> threads;
  void add(const msg::RotorCmd& s) {
    std::lock_guard lock(mutex);
    samples.push_back(s);
    at.push_back(std::chrono::steady_clock::now());
    threads.push_back(std::this_thread::get_id());
  }
  std::size_t size() {
    std::lock_guard lock(mutex);
    return samples.size();
  }
};

msg::RotorCmd rotor(int64_t step) {
  msg::RotorCmd c;
  c.uav_id = 2;
  c.header.step = step;
  c.header.seq = static_cast<uint64_t>(step + 1);
  for (int i = 0; i < 4; ++i) c.rotor_speed_radps[static_cast<std::size_t>(i)] = 500.0 + static_cast<double>(step) + i;
  return c;
}

}  // namespace

TEST(FaultStage, CorruptsExactlyTheWindowRotatingTheKindAndCounts) {
  const std::string topic = "tandem/stage_corrupt";
  Received got;
  auto handler = [&](const msg::RotorCmd& s, const bus::SampleInfo&) { got.add(s); };
  {
    bus::detail::FaultStage<msg::RotorCmd, decltype(handler)> stage(compiled("corrupt:stage_corrupt@0.01+0.008", topic, 0.001),
                                                                    handler);
    for (int64_t k = 0; k < 30; ++k) {
      auto s = rotor(k);
      stage.push(s, bus::SampleInfo{});
    }
  }
  ASSERT_EQ(got.size(), 30u);
  int corrupted = 0;
  for (int64_t k = 0; k < 30; ++k) {
    const auto& s = got.samples[static_cast<std::size_t>(k)];
    const auto original = rotor(k);
    EXPECT_EQ(s.header, original.header);
    EXPECT_EQ(s.uav_id, original.uav_id);
    if (k < 10 || k >= 18) {
      EXPECT_EQ(s, original) << "step " << k << " is outside the window";
      continue;
    }
    const double v = s.rotor_speed_radps[1];
    switch (corrupted++ % 4) {
      case 0: EXPECT_TRUE(std::isnan(v)) << k; break;
      case 1: EXPECT_EQ(v, INFINITY) << k; break;
      case 2: EXPECT_EQ(v, -INFINITY) << k; break;
      case 3: EXPECT_EQ(v, 1e12) << k; break;
    }
    EXPECT_TRUE(tandem::runtime::first_non_finite(s) || tandem::runtime::first_out_of_bounds(s)) << k;
  }
  EXPECT_EQ(corrupted, 8);
  EXPECT_EQ(counters_of(topic), (bus::FaultCounters{0, 8, 0}));
  EXPECT_EQ(got.threads.front(), std::this_thread::get_id()) << "without a delay, delivery is inline";
}

TEST(FaultStage, DropsAreCountedAndMatchTheDecisions) {
  const std::string topic = "tandem/stage_drop";
  const auto faults = compiled("drop:stage_drop@0.1+0.2=0.5", topic, 0.001, 3);
  Received got;
  auto handler = [&](const msg::RotorCmd& s, const bus::SampleInfo&) { got.add(s); };
  bus::detail::FaultStage<msg::RotorCmd, decltype(handler)> stage(faults, handler);
  std::vector<int64_t> expected;
  for (int64_t k = 0; k < 400; ++k) {
    auto s = rotor(k);
    if (!faults->decide(k, bus::sample_identity(s)).drop) expected.push_back(k);
    stage.push(s, bus::SampleInfo{});
  }
  std::vector<int64_t> steps;
  for (const auto& s : got.samples) steps.push_back(s.header.step);
  EXPECT_EQ(steps, expected);
  const uint64_t dropped = 400 - expected.size();
  EXPECT_NEAR(static_cast<double>(dropped), 100.0, 30.0);   // half of the 200 steps in the window
  EXPECT_EQ(counters_of(topic).dropped, dropped);
  for (int64_t k : {0, 99, 300, 399}) EXPECT_NE(std::find(steps.begin(), steps.end(), k), steps.end()) << k;
}

TEST(FaultStage, DelayHoldsEverySampleKeepsOrderAndUsesItsOwnThread) {
  const std::string topic = "tandem/stage_delay";
  Received got;
  auto handler = [&](const msg::RotorCmd& s, const bus::SampleInfo&) { got.add(s); };
  std::vector<std::chrono::steady_clock::time_point> pushed;
  {
    bus::detail::FaultStage<msg::RotorCmd, decltype(handler)> stage(compiled("delay:stage_delay@0.005=20", topic, 0.001),
                                                                    handler);
    for (int64_t k = 0; k < 20; ++k) {
      auto s = rotor(k);
      pushed.push_back(std::chrono::steady_clock::now());
      stage.push(s, bus::SampleInfo{});
      std::this_thread::sleep_for(1ms);
    }
    const auto end = std::chrono::steady_clock::now() + 2s;
    while (got.size() < 20 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(got.samples[i].header.step, static_cast<int64_t>(i)) << "order";
    EXPECT_NE(got.threads[i], std::this_thread::get_id()) << "delivered on the stage's thread";
    if (i >= 5) {
      EXPECT_GE(got.at[i] - pushed[i], 20ms) << "step " << i;
    }
  }
  EXPECT_EQ(counters_of(topic).delayed, 15u);
}

TEST(FaultStage, DestroyingTheStageDiscardsPendingSamplesPromptly) {
  const std::string topic = "tandem/stage_pending";
  std::atomic<int> delivered{0};
  auto handler = [&](const msg::RotorCmd&, const bus::SampleInfo&) { ++delivered; };
  const auto t0 = std::chrono::steady_clock::now();
  {
    bus::detail::FaultStage<msg::RotorCmd, decltype(handler)> stage(compiled("delay:stage_pending@0=2000", topic, 0.001),
                                                                    handler);
    for (int64_t k = 0; k < 5; ++k) {
      auto s = rotor(k);
      stage.push(s, bus::SampleInfo{});
    }
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s) << "the destructor waited for the delay";
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(delivered.load(), 0);
}

TEST(FaultCounters, TotalsSumTopicsAndReset) {
  bus::reset_fault_counters();
  const auto a = compiled("drop:tot_a@0+1=1", "tandem/tot_a", 0.001);
  const auto b = compiled("drop:tot_b@0+1=1", "tandem/tot_b", 0.001);
  auto ha = [](const msg::RotorCmd&, const bus::SampleInfo&) {};
  bus::detail::FaultStage<msg::RotorCmd, decltype(ha)> sa(a, ha), sb(b, ha);
  for (int64_t k = 0; k < 3; ++k) {
    auto s = rotor(k);
    sa.push(s, {});
  }
  auto s = rotor(0);
  sb.push(s, {});
  EXPECT_EQ(bus::fault_counters(), (bus::FaultCounters{4, 0, 0}));
  EXPECT_EQ(counters_of("tandem/tot_a").dropped, 3u);
  bus::reset_fault_counters();
  EXPECT_EQ(bus::fault_counters(), (bus::FaultCounters{}));
}
