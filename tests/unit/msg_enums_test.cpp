// The IDL's enums as tools/idlgen generates them (tandem/msg/enums.hpp): one text form per
// enumerator, parsed back, and wire ordinals checked against the enum's range.
#include <gtest/gtest.h>

#include <string>

#include "tandem/msg/enums.hpp"

namespace msg = tandem::msg;

namespace {

template <msg::IdlEnum E>
void expect_round_trips() {
  const auto& names = msg::EnumInfo<E>::kNames;
  ASSERT_FALSE(names.empty());
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto value = msg::enum_from_value<E>(i);
    ASSERT_TRUE(value.has_value()) << msg::EnumInfo<E>::kIdlName << " ordinal " << i;
    EXPECT_EQ(msg::to_value(*value), i);
    EXPECT_EQ(msg::to_string(*value), names[i]);
    EXPECT_EQ(msg::enum_from_string<E>(names[i]), value) << names[i];
  }
  EXPECT_FALSE(msg::enum_from_value<E>(names.size()).has_value());
  EXPECT_FALSE(msg::enum_from_value<E>(255).has_value());
  EXPECT_FALSE(msg::enum_from_string<E>("").has_value());
  EXPECT_FALSE(msg::enum_from_string<E>(std::string(names[0]) + " ").has_value());
}

}  // namespace

TEST(MsgEnums, EveryEnumeratorRoundTripsThroughItsTextAndOrdinal) {
  expect_round_trips<msg::MissionPhase>();
  expect_round_trips<msg::RotorMode>();
  expect_round_trips<msg::ServiceState>();
  expect_round_trips<msg::FailsafeMode>();
}

TEST(MsgEnums, TextIsTheEnumeratorWithoutItsPrefixLowerCaseWithHyphens) {
  // FAILSAFE_STATE_LOST, ROTOR_RAMP_DOWN, FAILSAFE_LAND_LOST_UAV_AT_REST in the IDL.
  EXPECT_EQ(msg::to_string(msg::FailsafeMode::state_lost), "state-lost");
  EXPECT_EQ(msg::to_string(msg::RotorMode::ramp_down), "ramp-down");
  EXPECT_EQ(msg::to_string(msg::FailsafeMode::land_lost_uav_at_rest), "land-lost-uav-at-rest");
  EXPECT_EQ(msg::enum_from_string<msg::FailsafeMode>("hold-command"), msg::FailsafeMode::hold_command);
  EXPECT_FALSE(msg::enum_from_string<msg::FailsafeMode>("state_lost").has_value());
  EXPECT_FALSE(msg::enum_from_string<msg::FailsafeMode>("STATE-LOST").has_value());
}

TEST(MsgEnums, OrdinalsAreTheIdlDeclarationOrder) {
  // What a uint8 field carries; recorded flights and other participants read these numbers.
  EXPECT_EQ(msg::to_value(msg::MissionPhase::ground), 0);
  EXPECT_EQ(msg::to_value(msg::MissionPhase::interactive), 2);
  EXPECT_EQ(msg::to_value(msg::MissionPhase::landed), 4);
  EXPECT_EQ(msg::to_value(msg::RotorMode::normal), 0);
  EXPECT_EQ(msg::to_value(msg::RotorMode::ready), 5);
  EXPECT_EQ(msg::to_value(msg::ServiceState::stopping), 4);
  EXPECT_EQ(msg::EnumInfo<msg::FailsafeMode>::kNames.size(), 11u);
}

TEST(MsgEnums, AnOutOfRangeValueHasNoText) {
  EXPECT_EQ(msg::to_string(static_cast<msg::RotorMode>(200)), "(invalid)");
}
