// Topic names: each UAV's slice of the allocation is its own topic under tandem/allocation,
// and every slice is a hot-standby topic (EXCLUSIVE ownership with standby on).
#include <gtest/gtest.h>

#include <stdexcept>

#include "tandem/runtime/topics.hpp"

namespace {

namespace topics = tandem::runtime::topics;
using tandem::runtime::is_standby_topic;

TEST(AllocationSlices, OneTopicPerUavUnderTheAllocation) {
  EXPECT_EQ(topics::allocation_slice(1), "tandem/allocation/uav1");
  EXPECT_EQ(topics::allocation_slice(16), "tandem/allocation/uav16");
  EXPECT_EQ(topics::allocation_slice(2).rfind(topics::allocation + "/", 0), 0u);
  EXPECT_THROW(topics::allocation_slice(0), std::invalid_argument);
}

TEST(AllocationSlices, RecognisedAndNothingElse) {
  EXPECT_TRUE(topics::is_allocation_slice("tandem/allocation/uav1"));
  EXPECT_TRUE(topics::is_allocation_slice(topics::allocation_slice(12)));
  EXPECT_FALSE(topics::is_allocation_slice(topics::allocation));
  EXPECT_FALSE(topics::is_allocation_slice("tandem/allocation/uav"));
  EXPECT_FALSE(topics::is_allocation_slice("tandem/allocation/uav1x"));
  EXPECT_FALSE(topics::is_allocation_slice("tandem/allocation/agent1"));
  EXPECT_FALSE(topics::is_allocation_slice(topics::rotor_cmd));
}

TEST(AllocationSlices, EverySliceIsAStandbyTopic) {
  EXPECT_TRUE(is_standby_topic(topics::allocation_slice(1)));
  EXPECT_TRUE(is_standby_topic(topics::allocation_slice(8)));
  EXPECT_TRUE(is_standby_topic(topics::setpoint));
  EXPECT_TRUE(is_standby_topic(topics::wrench_cmd));
  EXPECT_FALSE(is_standby_topic(topics::rotor_cmd));
  EXPECT_FALSE(is_standby_topic(topics::state));
}

}  // namespace
