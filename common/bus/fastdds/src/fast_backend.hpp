// Internals of the Fast DDS backend, shared by its translation units (as the Cyclone backend's
// cyclone_backend.hpp): the QoS mapping, the participant ids, the state a participant's writers
// and readers share, and the factories of the endpoints and the participant.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastrtps/config.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "discovery.hpp"
#include "fastdds_types.hpp"
#include "tandem/bus/backend.hpp"

namespace tandem::bus::fastdds {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;
using fastdds_gen::TypeEntry;

// qos.cpp: durations, the QoS checks and mapping, the wall clock of SampleInfo.
Duration_t to_duration(Duration d);
Duration_t to_finite_duration(Duration d);
int64_t realtime_ns();
void check_qos(const Qos& qos, const std::string& topic);

// Keyed topics hold one history per instance: enough instances for every UAV, sensor and
// service of a deployment, each with the requested depth.
constexpr int32_t kMaxInstances = 256;

template <class EntityQos>
void apply_common(EntityQos& q, const Qos& qos) {
  q.reliability().kind = qos.reliability == Reliability::reliable
                             ? dds::RELIABLE_RELIABILITY_QOS
                             : dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = qos.durability == Durability::transient_local
                            ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                            : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = qos.history_depth;
  q.resource_limits().max_instances = kMaxInstances;
  q.resource_limits().max_samples_per_instance = qos.history_depth;
  q.resource_limits().max_samples = kMaxInstances * qos.history_depth;
  q.resource_limits().allocated_samples = std::min(100, kMaxInstances * qos.history_depth);
  q.deadline().period = to_duration(qos.deadline);
  q.liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
  q.liveliness().lease_duration = to_duration(qos.liveliness_lease);
  q.ownership().kind = qos.ownership == Ownership::exclusive ? dds::EXCLUSIVE_OWNERSHIP_QOS
                                                             : dds::SHARED_OWNERSHIP_QOS;
  // Shared memory data exchange would leave /dev/shm files behind killed processes; the
  // transport is UDP only anyway.
  q.data_sharing().off();
}

// participant_ids.cpp: ids chosen here, not by Fast DDS.
int reserve_participant_id(const dds::DomainParticipantQos& qos, int domain_id);
void release_participant_id(int id);

// Says on stderr (the service's log) which remote participants DDS Security turned away:
// the only trace an intruder leaves, since it never matches an endpoint.
// The participant's one listener: DDS Security's authentication failures, and discovery for
// a monitor (forwarded to the DiscoveryListener when the participant tracks discovery).
class SecurityListener final : public dds::DomainParticipantListener {
 public:
  SecurityListener(std::string name, DiscoveryListener* discovery) : name_(std::move(name)), discovery_(discovery) {}
  void on_participant_discovery(dds::DomainParticipant* p, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    if (discovery_) discovery_->on_participant_discovery(p, std::move(info));
  }
  void on_subscriber_discovery(dds::DomainParticipant* p, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    if (discovery_) discovery_->on_subscriber_discovery(p, std::move(info));
  }
  void on_publisher_discovery(dds::DomainParticipant* p, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (discovery_) discovery_->on_publisher_discovery(p, std::move(info));
  }
#if HAVE_SECURITY
  void onParticipantAuthentication(dds::DomainParticipant*,
                                     eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    std::ostringstream guid;
    guid << info.guid.guidPrefix;
    std::fprintf(stderr, "tandem bus (fastdds): participant '%s': DDS Security rejected remote participant %s "
                 "(authentication failed: no valid identity from this keystore's CA)\n",
                 name_.c_str(), guid.str().c_str());
  }
#endif

 private:
  std::string name_;
  DiscoveryListener* discovery_;
};

// What a participant's writers and readers share; it lives until the last of them is gone,
// whatever order the application destroys them in (participant_state.cpp).
struct ParticipantState {
  dds::DomainParticipant* participant = nullptr;
  std::unique_ptr<SecurityListener> listener;  // outlives the participant (deleted after it)
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  int participant_id = -1;  // reserved by reserve_participant_id, or -1
  // Appended to endpoint creation errors when DDS Security is on: access control refuses
  // topics the participant's permissions do not grant.
  std::string security_hint;
  std::mutex mutex;
  struct TopicEntry {
    dds::Topic* topic;
    const TypeEntry* type;
  };
  std::map<std::string, TopicEntry> topics;
  // Set when the participant was created with track_discovery; outlives the participant (the
  // destructor body deletes the participant before members go).
  std::unique_ptr<DiscoveryListener> discovery;
  std::string user_data;

  ~ParticipantState();
  // One Topic per name, shared by the participant's writers and readers; each type registered
  // once.
  TopicEntry topic(const std::string& name, const std::string& type_name);
};

// writer.cpp, reader.cpp, participant.cpp
std::unique_ptr<RawWriter> make_writer(std::shared_ptr<ParticipantState> state, const std::string& topic,
                                       const std::string& type_name, const Qos& qos);
std::unique_ptr<RawReader> make_reader(std::shared_ptr<ParticipantState> state, const std::string& topic,
                                       const std::string& type_name, const Qos& qos);
std::unique_ptr<RawParticipant> make_participant(std::shared_ptr<ParticipantState> state);
/// The DDS Security plugins and the enclave's files (docs/security.md), as participant properties.
void add_security_properties(dds::DomainParticipantQos& qos, const std::string& dir);
/// What a monitor reads of a participant from built-in discovery (name, pid, host, vendor).
std::string user_data(const std::string& name);
/// Every statistics topic of Fast DDS 2.9, as the "fastdds.statistics" property takes them.
extern const char* const kStatisticsTopics;

}  // namespace tandem::bus::fastdds
