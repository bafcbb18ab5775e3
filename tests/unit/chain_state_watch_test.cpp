// chain::StateWatch: the plant state is lost after the stale time, counting only time in which
// the watching agent ran.
#include <gtest/gtest.h>

#include "tandem/chain/state_watch.hpp"

using namespace std::chrono_literals;
using tandem::chain::StateWatch;

namespace {

// Checks every millisecond from `from` to `to` (inclusive); the first time lost() said true.
std::optional<StateWatch::Clock::time_point> watch(StateWatch& w, StateWatch::Clock::time_point from,
                                                   StateWatch::Clock::time_point to) {
  for (auto t = from; t <= to; t += 1ms) {
    if (w.lost(t)) return t;
  }
  return std::nullopt;
}

const StateWatch::Clock::time_point t0{};

}  // namespace

TEST(StateWatch, NothingIsLostBeforeTheFirstState) {
  StateWatch w(50ms);
  EXPECT_FALSE(watch(w, t0, t0 + 500ms));
}

TEST(StateWatch, LostOnceTheStaleTimeHasPassedWithoutAState) {
  StateWatch w(50ms);
  w.saw(t0);
  const auto lost = watch(w, t0, t0 + 200ms);
  ASSERT_TRUE(lost);
  EXPECT_EQ(*lost, t0 + 51ms);
  EXPECT_EQ(w.since(*lost), 51ms);
}

TEST(StateWatch, StatesInTimeKeepItAlive) {
  StateWatch w(50ms);
  for (auto t = t0; t < t0 + 1s; t += 1ms) {
    if ((t - t0) % 40ms == 0ms) w.saw(t);
    ASSERT_FALSE(w.lost(t)) << (t - t0).count();
  }
}

// The whole machine stood still 60 ms (the agent's watch with it): not a loss of the plant.
TEST(StateWatch, AStallOfTheWatchItselfStartsANewWindow) {
  StateWatch w(50ms);
  w.saw(t0);
  EXPECT_FALSE(watch(w, t0, t0 + 10ms));
  EXPECT_FALSE(w.lost(t0 + 70ms)) << "the agent's own 60 ms stall counted as the plant's";
  // The plant resumes with the agent: its state arrives 2 ms later.
  EXPECT_FALSE(watch(w, t0 + 71ms, t0 + 72ms));
  w.saw(t0 + 72ms);
  EXPECT_FALSE(watch(w, t0 + 73ms, t0 + 100ms));
  // A plant that did not resume is lost one stale time after the agent did.
  const auto lost = watch(w, t0 + 101ms, t0 + 300ms);
  ASSERT_TRUE(lost);
  EXPECT_EQ(*lost, t0 + 72ms + 51ms);
}

TEST(StateWatch, AShortStallOfTheWatchIsNotForgiven) {
  // 20 ms (under half the stale time) without a check: the state's age still counts it.
  StateWatch w(50ms);
  w.saw(t0);
  EXPECT_FALSE(watch(w, t0, t0 + 30ms));
  EXPECT_TRUE(w.lost(t0 + 51ms));
}

TEST(StateWatch, OnceLostAStallAfterwardsRestartsNothingUntilAStateArrives) {
  StateWatch w(50ms);
  w.saw(t0);
  ASSERT_TRUE(watch(w, t0, t0 + 100ms));
  // The agent stalls 500 ms while the plant is lost: still lost, and since() goes on (the
  // rotors' ramp-down is timed from it).
  EXPECT_TRUE(w.lost(t0 + 600ms));
  EXPECT_EQ(w.since(t0 + 600ms), 600ms);
  w.saw(t0 + 601ms);
  EXPECT_FALSE(w.lost(t0 + 602ms));
}
