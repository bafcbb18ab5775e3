// RawParticipant::discovery() on each backend (backend.hpp): a participant sees another one's
// name, USER_DATA, RTPS vendor id and endpoints (topic, type, kind, QoS), and itself as local.
// Across vendors and processes it is exercised by tests/integration/monitor_test.py.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"

namespace bus = tandem::bus;
namespace msg = tandem::msg;
using namespace std::chrono_literals;

namespace {

bus::ParticipantConfig config(const std::string& name, bool track) {
  bus::ParticipantConfig c;
  c.domain_id = bus::resolve_domain_id();
  c.name = name;
  c.track_discovery = track;
  return c;
}

class Discovery : public ::testing::TestWithParam<const char*> {};

TEST_P(Discovery, SeesAnotherParticipantAndItsEndpoints) {
  const bus::Vendor vendor = bus::parse_vendor(GetParam());
  const uint16_t vendor_id = vendor == bus::Vendor::fastdds ? 0x010f : 0x0110;
  auto observer = bus::Participant::create(vendor, config("observer", true));
  auto subject = bus::Participant::create(vendor, config("subject", false));
  bus::Qos reliable;
  bus::Qos best_effort;
  best_effort.reliability = bus::Reliability::best_effort;
  best_effort.durability = bus::Durability::volatile_;
  auto writer = subject.writer<msg::PlantState>("test/discovery_state", reliable);
  auto reader = subject.reader<msg::HumanWrench>("test/discovery_wrench", best_effort);

  const bus::DiscoveredParticipant* found = nullptr;
  bus::DiscoverySnapshot snap;
  const bus::DiscoveredEndpoint* w = nullptr;
  const bus::DiscoveredEndpoint* r = nullptr;
  for (auto until = std::chrono::steady_clock::now() + 15s; std::chrono::steady_clock::now() < until;) {
    snap = observer.discovery();
    found = nullptr;
    w = r = nullptr;
    for (const auto& p : snap.participants) {
      if (p.user_data.rfind("tandem;name=subject;", 0) == 0) found = &p;
    }
    for (const auto& e : snap.endpoints) {
      if (e.topic == "test/discovery_state") w = &e;
      if (e.topic == "test/discovery_wrench") r = &e;
    }
    if (found && w && r) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_NE(found, nullptr) << "the subject participant was not discovered";
  EXPECT_EQ(found->vendor_id, vendor_id);
  EXPECT_EQ(found->name, "subject");
  EXPECT_FALSE(found->local);
  EXPECT_NE(found->user_data.find(";vendor=" + std::string(GetParam())), std::string::npos) << found->user_data;
  EXPECT_EQ(found->guid.size(), 32u);
  int locals = 0;
  for (const auto& p : snap.participants) {
    if (p.local) {
      ++locals;
      EXPECT_NE(p.user_data.find("name=observer;"), std::string::npos) << p.user_data;
    }
  }
  EXPECT_EQ(locals, 1) << "the observer itself, once";

  ASSERT_NE(w, nullptr) << "the writer was not discovered";
  EXPECT_EQ(w->kind, bus::EndpointKind::writer);
  EXPECT_EQ(w->type_name, "tandem::PlantState");
  EXPECT_EQ(w->reliability, bus::Reliability::reliable);
  EXPECT_EQ(w->participant_guid, found->guid);
  ASSERT_NE(r, nullptr) << "the reader was not discovered";
  EXPECT_EQ(r->kind, bus::EndpointKind::reader);
  EXPECT_EQ(r->type_name, "tandem::HumanWrench");
  EXPECT_EQ(r->reliability, bus::Reliability::best_effort);
  EXPECT_EQ(r->participant_guid, found->guid);
}

INSTANTIATE_TEST_SUITE_P(Vendors, Discovery, ::testing::Values("fastdds", "cyclonedds"));

TEST(DiscoveryFast, WithoutTrackingSaysWhy) {
  auto p = bus::Participant::create(bus::Vendor::fastdds, config("untracked", false));
  try {
    p.discovery();
    FAIL() << "expected a BusError";
  } catch (const bus::BusError& e) {
    EXPECT_NE(std::string(e.what()).find("track_discovery"), std::string::npos) << e.what();
  }
}

}  // namespace
