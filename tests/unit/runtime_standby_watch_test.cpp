#include <gtest/gtest.h>

#include "tandem/runtime/standby_watch.hpp"

using tandem::runtime::StandbyWatch;

TEST(StandbyWatch, APrimaryThatDeliveredTheStepIsNotBehind) {
  StandbyWatch w;
  w.own(7, 1000);
  EXPECT_TRUE(w.primary_behind());   // nothing from the primary yet
  w.seen(7, 2000);                   // the primary's copy of step 7
  EXPECT_FALSE(w.primary_behind());
  w.seen(6, 900);                    // a late older sample changes nothing
  EXPECT_FALSE(w.primary_behind());
}

TEST(StandbyWatch, OwnSamplesDeliveredBackDoNotCountAsThePrimarys) {
  // Cyclone DDS: once the dead primary's lease ran out, the watch reader delivers the
  // backup's own samples (and its repeats).
  StandbyWatch w;
  w.own(3, 100);
  w.seen(3, 150);   // primary's step 3
  w.own(4, 200);
  w.seen(4, 200);   // own step 4 back
  w.own(4, 210);    // a repeat
  w.seen(4, 210);
  EXPECT_TRUE(w.primary_behind());
}

TEST(StandbyWatch, APrimaryAheadOfTheBackupIsNotBehind) {
  StandbyWatch w;
  w.seen(10, 5);
  w.own(9, 6);
  EXPECT_FALSE(w.primary_behind());
  w.own(11, 7);
  EXPECT_TRUE(w.primary_behind());
}

TEST(StandbyWatch, OnlyTheRecentOwnSamplesAreRemembered) {
  StandbyWatch w;
  w.own(1, 42);
  for (int i = 0; i < 300; ++i) w.own(2, 1000 + i);
  w.seen(1, 42);    // long forgotten as own: counted as another writer's (older, so harmless)
  EXPECT_TRUE(w.primary_behind());
  w.seen(2, 5);     // another writer's step 2
  EXPECT_FALSE(w.primary_behind());
}
