#include "discovery.hpp"

#include <cstdio>
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>

namespace tandem::bus::fastdds {

namespace rtps = eprosima::fastrtps::rtps;
namespace dds = eprosima::fastdds::dds;

std::string guid_text(const rtps::GUID_t& guid) {
  std::string out;
  char byte[3];
  for (auto b : guid.guidPrefix.value) {
    std::snprintf(byte, sizeof byte, "%02x", b);
    out += byte;
  }
  for (auto b : guid.entityId.value) {
    std::snprintf(byte, sizeof byte, "%02x", b);
    out += byte;
  }
  return out;
}

namespace {

std::string participant_of(const rtps::GUID_t& endpoint) {
  return guid_text(rtps::GUID_t(endpoint.guidPrefix, rtps::c_EntityId_RTPSParticipant));
}

template <class EndpointQos>
void fill_qos(DiscoveredEndpoint& e, const EndpointQos& qos) {
  e.reliability = qos.m_reliability.kind == dds::RELIABLE_RELIABILITY_QOS ? Reliability::reliable
                                                                           : Reliability::best_effort;
  e.durability = qos.m_durability.kind == dds::VOLATILE_DURABILITY_QOS ? Durability::volatile_
                                                                        : Durability::transient_local;
}

}  // namespace

void DiscoveryListener::on_participant_discovery(dds::DomainParticipant*,
                                                 rtps::ParticipantDiscoveryInfo&& info) {
  const std::string guid = guid_text(info.info.m_guid);
  std::lock_guard lock(mutex_);
  if (info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
      info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT) {
    participants_.erase(guid);
    // Its endpoints go with it: Fast DDS does not always report their removal one by one.
    const std::string prefix = guid.substr(0, 24);
    for (auto it = endpoints_.begin(); it != endpoints_.end();) {
      it = it->second.participant_guid.compare(0, 24, prefix) == 0 ? endpoints_.erase(it) : std::next(it);
    }
    return;
  }
  DiscoveredParticipant p;
  p.guid = guid;
  p.vendor_id = static_cast<uint16_t>((info.info.m_VendorId[0] << 8) | info.info.m_VendorId[1]);
  p.name = info.info.m_participantName.to_string();
  const auto& data = info.info.m_userData.data_vec();
  p.user_data.assign(data.begin(), data.end());
  participants_[guid] = std::move(p);
}

void DiscoveryListener::on_subscriber_discovery(dds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) {
  const std::string guid = guid_text(info.info.guid());
  std::lock_guard lock(mutex_);
  if (info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER) {
    endpoints_.erase(guid);
    return;
  }
  DiscoveredEndpoint e;
  e.guid = guid;
  e.participant_guid = participant_of(info.info.guid());
  e.kind = EndpointKind::reader;
  e.topic = info.info.topicName().to_string();
  e.type_name = info.info.typeName().to_string();
  fill_qos(e, info.info.m_qos);
  endpoints_[guid] = std::move(e);
}

void DiscoveryListener::on_publisher_discovery(dds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) {
  const std::string guid = guid_text(info.info.guid());
  std::lock_guard lock(mutex_);
  if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER) {
    endpoints_.erase(guid);
    return;
  }
  DiscoveredEndpoint e;
  e.guid = guid;
  e.participant_guid = participant_of(info.info.guid());
  e.kind = EndpointKind::writer;
  e.topic = info.info.topicName().to_string();
  e.type_name = info.info.typeName().to_string();
  fill_qos(e, info.info.m_qos);
  endpoints_[guid] = std::move(e);
}

DiscoverySnapshot DiscoveryListener::snapshot(const std::string& self) const {
  DiscoverySnapshot s;
  std::lock_guard lock(mutex_);
  for (const auto& [guid, p] : participants_) {
    s.participants.push_back(p);
    s.participants.back().local = guid == self;
  }
  for (const auto& [guid, e] : endpoints_) s.endpoints.push_back(e);
  return s;
}

}  // namespace tandem::bus::fastdds
