// ServiceRoster and expected_services: which services the plant waits for, when they are all
// ready, which were never heard, whether one is still running, what each rejected; and the sim
// clock file the runner reads.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "tandem/runtime/service_roster.hpp"

using namespace std::chrono_literals;
using tandem::msg::ServiceState;
using tandem::runtime::expected_services;
using tandem::runtime::ServiceRoster;
using tandem::runtime::SimClockFile;

TEST(ExpectedServices, DefaultIsTheChainAndEveryAgentNoneIsNoneAListIsTheList) {
  EXPECT_EQ(expected_services("default", 2, ""),
            (std::vector<std::string>{"force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator", "agent-1", "agent-2"}));
  EXPECT_TRUE(expected_services("none", 2, "recorder").empty());
  EXPECT_EQ(expected_services("admittance,,agent-1", 2, ""), (std::vector<std::string>{"admittance", "agent-1"}));
}

TEST(ExpectedServices, TheRecorderIsAddedOnce) {
  EXPECT_EQ(expected_services("admittance", 2, "recorder"), (std::vector<std::string>{"admittance", "recorder"}));
  EXPECT_EQ(expected_services("recorder,admittance", 2, "recorder"), (std::vector<std::string>{"recorder", "admittance"}));
}

TEST(ServiceRoster, AllReadyOnlyOnceEveryNamedServiceSaidReadyOrLater) {
  ServiceRoster roster;
  const auto now = ServiceRoster::Clock::now();
  const std::vector<std::string> names{"admittance", "agent-1"};
  EXPECT_FALSE(roster.all_ready(names));
  EXPECT_EQ(roster.unheard(names), "admittance, agent-1");
  roster.heard("admittance", static_cast<uint8_t>(ServiceState::starting), 0, now);
  roster.heard("agent-1", static_cast<uint8_t>(ServiceState::running), 0, now);
  EXPECT_FALSE(roster.all_ready(names));
  EXPECT_EQ(roster.unheard(names), "");
  roster.heard("admittance", static_cast<uint8_t>(ServiceState::ready), 0, now);
  EXPECT_TRUE(roster.all_ready(names));
  EXPECT_TRUE(roster.all_ready({}));
}

TEST(ServiceRoster, AServiceIsAliveWhileItsLastHeartbeatIsRecent) {
  ServiceRoster roster;
  const auto t0 = ServiceRoster::Clock::now();
  EXPECT_FALSE(roster.alive("agent-1", t0, 300ms));
  roster.heard("agent-1", static_cast<uint8_t>(ServiceState::running), 0, t0);
  EXPECT_TRUE(roster.alive("agent-1", t0 + 299ms, 300ms));
  EXPECT_FALSE(roster.alive("agent-1", t0 + 300ms, 300ms));
  EXPECT_FALSE(roster.alive("agent-2", t0, 300ms));
}

TEST(ServiceRoster, TheRejectedCountsAreEachServicesLast) {
  ServiceRoster roster;
  const auto now = ServiceRoster::Clock::now();
  roster.heard("allocator", 2, 3, now);
  roster.heard("allocator", 2, 7, now);
  roster.heard("agent-1", 2, 1, now);
  EXPECT_EQ(roster.samples_rejected(), (std::map<std::string, uint64_t>{{"agent-1", 1}, {"allocator", 7}}));
}

TEST(SimClockFile, WritesTheSimTimeEveryTwentySteps) {
  const auto dir = std::filesystem::temp_directory_path() / ("tandem-simclock-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "clock";
  const SimClockFile file(path.string());
  file.publish(19, 0.001);
  EXPECT_FALSE(std::filesystem::exists(path));
  file.publish(40, 0.001);
  std::string text;
  std::getline(std::ifstream(path), text);
  EXPECT_EQ(text, "0.040000");
  file.publish(41, 0.001);   // not a 20th step: unchanged
  std::getline(std::ifstream(path), text);
  EXPECT_EQ(text, "0.040000");
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  std::filesystem::remove_all(dir);
  SimClockFile("").publish(20, 0.001);   // no path: nothing, no error
}
