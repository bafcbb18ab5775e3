// The Fast DDS 2.9 implementation of the bus backend interface (backend.hpp), on the DDS API
// (eprosima::fastdds::dds). Samples are converted between tandem::msg structs and fastddsgen's
// types with the code emit_fastdds.py generates from the IDL.
#include "capturing_type.hpp"
#include "tandem/bus/wait.hpp"
#include <arpa/inet.h>
#include <fastrtps/config.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "discovery.hpp"
#include "fastdds_types.hpp"
#include "profiles.hpp"
#include "tandem/bus/backend.hpp"

namespace tandem::bus::fastdds {
namespace {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;
using fastdds_gen::TypeEntry;


// Fast DDS durations; zero means "not set" in tandem::bus::Qos, i.e. infinite.
Duration_t to_duration(Duration d) {
  if (d <= Duration::zero()) return eprosima::fastrtps::c_TimeInfinite;
  const int64_t ns = d.count();
  return Duration_t(static_cast<int32_t>(ns / 1'000'000'000),
                    static_cast<uint32_t>(ns % 1'000'000'000));
}

Duration_t to_finite_duration(Duration d) {
  const int64_t ns = std::max<int64_t>(0, d.count());
  return Duration_t(static_cast<int32_t>(ns / 1'000'000'000),
                    static_cast<uint32_t>(ns % 1'000'000'000));
}

int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void check_qos(const Qos& qos, const std::string& topic) {
  if (qos.history_depth < 1) {
    throw BusError("topic '" + topic + "': history depth " + std::to_string(qos.history_depth) +
                   " is not valid: expected at least 1 (KEEP_LAST)");
  }
  if (qos.deadline < Duration::zero() || qos.liveliness_lease < Duration::zero()) {
    throw BusError("topic '" + topic + "': negative deadline or liveliness lease: expected zero "
                   "(off) or a positive duration");
  }
}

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

// Participant ids, chosen here rather than by Fast DDS: 2.9 never reuses an id within a
// process, and discovery only probes the ports of ids below maxInitialPeersRange, so a process
// that had created 60 participants could no longer discover or be discovered.
constexpr int kParticipantIds = 60;  // = maxInitialPeersRange of deploy/fast/*.xml
std::mutex g_ids_mutex;
std::set<int> g_ids_in_use;

// True if nothing (another process) holds this UDP port on `address`.
bool udp_port_free(const std::string& address, uint32_t port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return true;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = inet_pton(AF_INET, address.c_str(), &addr.sin_addr) == 1 &&
                  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  close(fd);
  return ok;
}

// The lowest id not used in this process whose well-known metatraffic unicast port is free;
// -1 (Fast DDS decides) if there is none.
int reserve_participant_id(const dds::DomainParticipantQos& qos, int domain_id) {
  const auto& port = qos.wire_protocol().port;
  std::string address = "127.0.0.1";
  for (const auto& d : qos.transport().user_transports) {
    auto udp = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(d);
    if (udp && !udp->interfaceWhiteList.empty()) address = udp->interfaceWhiteList.front();
  }
  std::lock_guard lock(g_ids_mutex);
  for (int id = 0; id < kParticipantIds; ++id) {
    if (g_ids_in_use.count(id)) continue;
    const uint32_t unicast = port.portBase + port.domainIDGain * static_cast<uint32_t>(domain_id) +
                             port.offsetd1 + port.participantIDGain * static_cast<uint32_t>(id);
    if (!udp_port_free(address, unicast)) continue;
    g_ids_in_use.insert(id);
    return id;
  }
  return -1;
}

void release_participant_id(int id) {
  std::lock_guard lock(g_ids_mutex);
  g_ids_in_use.erase(id);
}

// What a participant's writers and readers share; it lives until the last of them is gone,
// whatever order the application destroys them in.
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

  ~ParticipantState() {
    if (participant) {
      participant->delete_contained_entities();
      dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    }
    if (participant_id >= 0) release_participant_id(participant_id);
  }

  // One Topic per name, shared by the participant's writers and readers; each type registered
  // once.
  TopicEntry topic(const std::string& name, const std::string& type_name) {
    std::lock_guard lock(mutex);
    if (auto it = topics.find(name); it != topics.end()) {
      if (type_name != it->second.type->name) {
        throw BusError("topic '" + name + "' has type " + it->second.type->name +
                       " in this participant: cannot use it with type " + type_name);
      }
      return it->second;
    }
    const TypeEntry* type = fastdds_gen::find_type(type_name);
    if (!type) {
      std::string known;
      for (auto* t = fastdds_gen::types_begin(); t != fastdds_gen::types_end(); ++t) {
        known += (known.empty() ? "" : ", ") + std::string(t->name);
      }
      throw BusError("topic '" + name + "': no Fast DDS type '" + type_name +
                     "' in this build: expected one of " + known);
    }
    if (!participant->find_type(type->name).get()) {
      dds::TypeSupport support(new fastdds_detail::CapturingType(type->create_type()));
      // No type object/information: Cyclone DDS rejects Fast DDS's TYPE_INFORMATION and then no
      // data flows between the vendors even though both report a match.
      support->auto_fill_type_information(false);
      support->auto_fill_type_object(false);
      if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
        throw BusError("Fast DDS could not register type " + type_name + " for topic '" + name + "'" + security_hint);
      }
    }
    dds::Topic* t = participant->create_topic(name, type->name, dds::TOPIC_QOS_DEFAULT);
    if (!t) {
      throw BusError("Fast DDS could not create topic '" + name + "' of type " + type_name + security_hint);
    }
    return topics.emplace(name, TopicEntry{t, type}).first->second;
  }
};

class FastWriter final : public RawWriter {
 public:
  FastWriter(std::shared_ptr<ParticipantState> state, const std::string& topic,
             const std::string& type_name, const Qos& qos)
      : state_(std::move(state)), topic_name_(topic) {
    check_qos(qos, topic);
    auto entry = state_->topic(topic, type_name);
    type_ = entry.type;
    dds::DataWriterQos wq;  // vendor defaults, not whatever an XML default profile says
    apply_common(wq, qos);
    if (qos.liveliness_lease > Duration::zero()) {
      // An AUTOMATIC writer asserts liveliness at this period; a third of the lease leaves
      // room for two lost assertions.
      wq.liveliness().announcement_period = to_finite_duration(qos.liveliness_lease / 3);
    }
    wq.ownership_strength().value = static_cast<uint32_t>(std::max<int32_t>(0, qos.ownership_strength));
    // Synchronous: the sample is sent from write() itself, no hand-off to a sender thread.
    wq.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
    sample_ = type_->create_sample();
    writer_ = state_->publisher->create_datawriter(entry.topic, wq, nullptr, dds::StatusMask::none());
    if (!writer_) {
      type_->delete_sample(sample_);
      throw BusError("Fast DDS could not create a writer on topic '" + topic + "' (type " +
                     type_name + "): see the Fast DDS log for the QoS it rejected" + state_->security_hint);
    }
  }

  ~FastWriter() override {
    state_->publisher->delete_datawriter(writer_);
    type_->delete_sample(sample_);
  }

  void write(const void* sample) override {
    std::lock_guard lock(mutex_);
    type_->to_fast(sample, sample_);
    if (!writer_->write(sample_)) {
      throw BusError("Fast DDS failed to write a sample on topic '" + topic_name_ + "' (type " +
                     type_->name + "): expected the writer's history to accept it");
    }
  }

  WriterStatus status() const override {
    WriterStatus s;
    dds::PublicationMatchedStatus matched;
    if (writer_->get_publication_matched_status(matched) == ReturnCode_t::RETCODE_OK) {
      s.matched_readers = matched.current_count;
    }
    dds::OfferedDeadlineMissedStatus deadline;
    if (writer_->get_offered_deadline_missed_status(deadline) == ReturnCode_t::RETCODE_OK) {
      s.deadline_missed = deadline.total_count;
    }
    return s;
  }

  bool wait_for_readers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_readers; }, count, timeout);
  }

  void set_ownership_strength(int32_t strength) override {
    // Not under mutex_: set_qos sends a discovery update, and a write() waiting for mutex_ on
    // a middleware thread must not hold that up. The DataWriter synchronises itself.
    dds::DataWriterQos wq = writer_->get_qos();
    wq.ownership_strength().value = static_cast<uint32_t>(std::max<int32_t>(0, strength));
    if (writer_->set_qos(wq) != ReturnCode_t::RETCODE_OK) {
      throw BusError("Fast DDS refused ownership strength " + std::to_string(strength) + " for the writer on topic '" +
                     topic_name_ + "': expected a changeable OWNERSHIP_STRENGTH");
    }
  }

 private:
  std::shared_ptr<ParticipantState> state_;
  std::string topic_name_;
  const TypeEntry* type_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  std::mutex mutex_;
  void* sample_ = nullptr;  // reused for every write, guarded by mutex_
};

// Keeps the totals the interface promises: Fast DDS hands the listener a status and then
// resets its "change" fields, so the totals are accumulated here.
class ReaderListener final : public dds::DataReaderListener {
 public:
  void on_data_available(dds::DataReader*) override {
    std::shared_ptr<const std::function<void()>> callback;
    {
      std::lock_guard lock(mutex_);
      callback = callback_;
    }
    if (!callback) return;
    try {
      (*callback)();
    } catch (const std::exception& e) {
      // Nothing above this thread can handle it: report and keep the middleware running.
      std::fprintf(stderr, "tandem bus (fastdds): data callback threw: %s\n", e.what());
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    matched_.store(s.current_count);
  }
  void on_requested_deadline_missed(dds::DataReader*,
                                    const dds::RequestedDeadlineMissedStatus& s) override {
    deadline_missed_.fetch_add(std::max<uint32_t>(1, s.total_count_change));
  }
  void on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& s) override {
    alive_.store(s.alive_count);
    if (s.not_alive_count_change > 0) liveliness_changes_.fetch_add(s.not_alive_count_change);
  }
  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& s) override {
    samples_lost_.fetch_add(std::max<int32_t>(1, s.total_count_change));
  }

  void set_callback(std::function<void()> callback) {
    std::lock_guard lock(mutex_);
    callback_ = std::make_shared<const std::function<void()>>(std::move(callback));
  }

  static dds::StatusMask mask() {
    return dds::StatusMask::data_available() << dds::StatusMask::subscription_matched()
           << dds::StatusMask::requested_deadline_missed() << dds::StatusMask::liveliness_changed()
           << dds::StatusMask::sample_lost();
  }

  std::atomic<int> matched_{0};
  std::atomic<int> alive_{0};
  std::atomic<uint64_t> deadline_missed_{0};
  std::atomic<uint64_t> liveliness_changes_{0};
  std::atomic<uint64_t> samples_lost_{0};

 private:
  std::mutex mutex_;
  std::shared_ptr<const std::function<void()>> callback_;
};

class FastReader final : public RawReader {
 public:
  FastReader(std::shared_ptr<ParticipantState> state, const std::string& topic,
             const std::string& type_name, const Qos& qos)
      : state_(std::move(state)), topic_name_(topic) {
    check_qos(qos, topic);
    auto entry = state_->topic(topic, type_name);
    type_ = entry.type;
    dds::DataReaderQos rq;  // vendor defaults, not whatever an XML default profile says
    apply_common(rq, qos);
    sample_ = type_->create_sample();
    reader_ = state_->subscriber->create_datareader(entry.topic, rq, &listener_, ReaderListener::mask());
    if (!reader_) {
      type_->delete_sample(sample_);
      throw BusError("Fast DDS could not create a reader on topic '" + topic + "' (type " +
                     type_name + "): see the Fast DDS log for the QoS it rejected" + state_->security_hint);
    }
  }

  ~FastReader() override {
    reader_->set_listener(nullptr);
    state_->subscriber->delete_datareader(reader_);
    type_->delete_sample(sample_);
  }

  bool take(void* sample, SampleInfo* info) override {
    std::lock_guard lock(mutex_);
    dds::SampleInfo fast_info;
    while (reader_->take_next_sample(sample_, &fast_info) == ReturnCode_t::RETCODE_OK) {
      // Disposals and unregistrations carry no data.
      if (!fast_info.valid_data) continue;
      type_->from_fast(sample_, sample);
      if (info) {
        info->source_timestamp_ns = fast_info.source_timestamp.to_ns();
        info->reception_ns = realtime_ns();
      }
      return true;
    }
    return false;
  }

  bool take_serialized(std::vector<std::uint8_t>& bytes, SampleInfo* info) override {
    std::lock_guard lock(mutex_);
    dds::SampleInfo fast_info;
    const fastdds_detail::CapturingType::CaptureScope capture(bytes);
    while (reader_->take_next_sample(sample_, &fast_info) == ReturnCode_t::RETCODE_OK) {
      if (!fast_info.valid_data) continue;
      if (info) {
        info->source_timestamp_ns = fast_info.source_timestamp.to_ns();
        info->reception_ns = realtime_ns();
      }
      return true;
    }
    return false;
  }

  bool wait(Duration timeout) override {
    return reader_->wait_for_unread_message(to_finite_duration(timeout));
  }

  void set_on_data(std::function<void()> callback) override {
    listener_.set_callback(std::move(callback));
  }

  ReaderStatus status() const override {
    ReaderStatus s;
    dds::SubscriptionMatchedStatus matched;
    s.matched_writers = reader_->get_subscription_matched_status(matched) == ReturnCode_t::RETCODE_OK
                            ? matched.current_count
                            : listener_.matched_.load();
    s.alive_writers = listener_.alive_.load();
    s.deadline_missed = listener_.deadline_missed_.load();
    s.liveliness_changes = listener_.liveliness_changes_.load();
    s.samples_lost = listener_.samples_lost_.load();
    return s;
  }

  bool wait_for_writers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_writers; }, count, timeout);
  }

 private:
  std::shared_ptr<ParticipantState> state_;
  std::string topic_name_;
  const TypeEntry* type_ = nullptr;
  ReaderListener listener_;
  dds::DataReader* reader_ = nullptr;
  std::mutex mutex_;
  void* sample_ = nullptr;  // reused for every take, guarded by mutex_
};

class FastParticipant final : public RawParticipant {
 public:
  explicit FastParticipant(std::shared_ptr<ParticipantState> state) : state_(std::move(state)) {}

  std::unique_ptr<RawWriter> create_writer(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return std::make_unique<FastWriter>(state_, topic, type_name, qos);
  }
  std::unique_ptr<RawReader> create_reader(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return std::make_unique<FastReader>(state_, topic, type_name, qos);
  }
  // Asked of the participant itself, not of the configuration: the authentication plugin
  // replaces the GUID prefix of a participant it validated with one derived from its
  // certificate, whose first bit is 1 (DDS Security 1.1, 9.3.3). Fast DDS's own prefixes start
  // with its vendor id 0x01 0x0f, so the bit is 0 on every participant without security.
  bool security_active() const override {
#if HAVE_SECURITY
    return (state_->participant->guid().guidPrefix.value[0] & 0x80) != 0;
#else
    return false;
#endif
  }

  DiscoverySnapshot discovery() override {
    if (!state_->discovery) {
      throw BusError("this Fast DDS participant was created without track_discovery: Fast DDS "
                     "reports discovery only to a listener installed at creation");
    }
    const std::string self = guid_text(state_->participant->guid());
    DiscoverySnapshot s = state_->discovery->snapshot(self);
    // Fast DDS does not report a participant to its own listener: add it, as Cyclone does.
    bool have_self = false;
    for (const auto& p : s.participants) have_self = have_self || p.local;
    if (!have_self) {
      DiscoveredParticipant p;
      p.guid = self;
      p.vendor_id = 0x010f;
      p.name = state_->participant->get_qos().name().to_string();
      p.user_data = state_->user_data;
      p.local = true;
      s.participants.insert(s.participants.begin(), std::move(p));
    }
    return s;
  }

 private:
  std::shared_ptr<ParticipantState> state_;
};

// The DDS Security plugins and the enclave's files (docs/security.md), as participant
// properties. Fast DDS ignores an XML profile it did not load, so security is configured here
// in code, and then checked on the created participant (security_active).
void add_security_properties(dds::DomainParticipantQos& qos, const std::string& dir) {
#if HAVE_SECURITY
  auto file = [&dir](const char* name) { return "file://" + dir + "/" + name; };
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file("identity_ca.cert.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file("cert.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file("key.pem"));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file("permissions_ca.cert.pem"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file("governance.p7s"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file("permissions.p7s"));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
#else
  (void)qos;
  throw BusError("DDS Security was asked for (" + dir + ") but this Fast DDS library was built without it");
#endif
}

// Every statistics topic of Fast DDS 2.9 (fastdds/statistics/topic_names.hpp), by the names
// the "fastdds.statistics" property takes.
constexpr const char* kStatisticsTopics =
    "HISTORY_LATENCY_TOPIC;NETWORK_LATENCY_TOPIC;PUBLICATION_THROUGHPUT_TOPIC;"
    "SUBSCRIPTION_THROUGHPUT_TOPIC;RTPS_SENT_TOPIC;RTPS_LOST_TOPIC;HEARTBEAT_COUNT_TOPIC;"
    "ACKNACK_COUNT_TOPIC;NACKFRAG_COUNT_TOPIC;GAP_COUNT_TOPIC;DATA_COUNT_TOPIC;RESENT_DATAS_TOPIC;"
    "SAMPLE_DATAS_TOPIC;PDP_PACKETS_TOPIC;EDP_PACKETS_TOPIC;DISCOVERY_TOPIC;PHYSICAL_DATA_TOPIC";

std::string user_data(const std::string& name) {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return "tandem;name=" + name + ";pid=" + std::to_string(getpid()) + ";host=" + host +
         ";vendor=fastdds";
}

class FastBackend final : public Backend {
 public:
  FastBackend() {
    // No intra-process shortcut: with it Fast DDS runs a reader's listener inside the writer's
    // write() call (a writer holding a lock its own reader's callback takes would deadlock),
    // and endpoints in one process would not use the transport the system runs on.
    auto settings = eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  }
  std::string vendor() const override { return "fastdds"; }
  std::string library_version() const override {
#ifdef FASTRTPS_VERSION_STR
    return "Fast DDS " FASTRTPS_VERSION_STR;
#else
    return "Fast DDS (unknown version)";
#endif
  }

  std::unique_ptr<RawParticipant> create_participant(const ParticipantConfig& config) override {
    if (config.domain_id < 0 || config.domain_id > 232) {
      throw BusError("DDS domain id " + std::to_string(config.domain_id) +
                     " is out of range: expected 0..232");
    }
    dds::DomainParticipantQos qos = participant_qos(config);
    qos.name(config.name.empty() ? "tandem" : config.name);
    if (config.participant_lease_ms > 0) {
      auto& discovery = qos.wire_protocol().builtin.discovery_config;
      discovery.leaseDuration = to_finite_duration(std::chrono::milliseconds(config.participant_lease_ms));
      discovery.leaseDuration_announcementperiod =
          to_finite_duration(std::chrono::milliseconds(participant_announcement_ms(config.participant_lease_ms)));
    }
    // A monitor reads who is who from built-in discovery.
    const std::string data = user_data(config.name);
    qos.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(data.begin(), data.end()));
    if (!config.security_dir.empty()) add_security_properties(qos, config.security_dir);

    if (config.fast_statistics) {
      // Fast DDS creates the statistics writers itself when it sees this property.
      qos.properties().properties().emplace_back("fastdds.statistics", kStatisticsTopics);
    }

    auto state = std::make_shared<ParticipantState>();
    state->user_data = data;
    if (config.track_discovery) state->discovery = std::make_unique<DiscoveryListener>();
    if (qos.wire_protocol().participant_id < 0) {
      state->participant_id = reserve_participant_id(qos, config.domain_id);
      qos.wire_protocol().participant_id = state->participant_id;
    }
    auto* factory = dds::DomainParticipantFactory::get_instance();
    state->listener = std::make_unique<SecurityListener>(config.name, state->discovery.get());
    if (!config.security_dir.empty()) {
      state->security_hint = "; DDS Security is on: does the grant in " + config.security_dir +
                             "/permissions.xml allow this topic? (the keystore grants what the service's "
                             "x-tandem block in the compose file lists)";
    }
    const bool listen = !config.security_dir.empty() || state->discovery;
    state->participant = factory->create_participant(config.domain_id, qos, listen ? state->listener.get() : nullptr,
                                                     dds::StatusMask::none());
    if (!state->participant) {
      throw BusError("Fast DDS could not create participant '" + config.name + "' on domain " +
                     std::to_string(config.domain_id) +
                     (config.security_dir.empty()
                          ? std::string(" (see the Fast DDS log)")
                          : " with DDS Security from " + config.security_dir +
                                " (the security plugins refused the identity, governance or "
                                "permissions; see the Fast DDS log above)"));
    }
    state->publisher = state->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    state->subscriber = state->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (!state->publisher || !state->subscriber) {
      throw BusError("Fast DDS could not create the publisher/subscriber of participant '" +
                     config.name + "'");
    }
    return std::make_unique<FastParticipant>(std::move(state));
  }
};

}  // namespace
}  // namespace tandem::bus::fastdds

extern "C" __attribute__((visibility("default"))) tandem::bus::Backend* tandem_bus_create_backend() {
  return new tandem::bus::fastdds::FastBackend();
}
