// A Fast DDS participant behind RawParticipant (its endpoints, security state and discovery),
// and what its creation needs: the security properties, the statistics topics, the user data.
#include <unistd.h>

#include "fast_backend.hpp"
#include "tandem/bus/enclave_files.hpp"

namespace tandem::bus::fastdds {

namespace {

class FastParticipant final : public RawParticipant {
 public:
  explicit FastParticipant(std::shared_ptr<ParticipantState> state) : state_(std::move(state)) {}

  std::unique_ptr<RawWriter> create_writer(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_writer(state_, topic, type_name, qos);
  }
  std::unique_ptr<RawReader> create_reader(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_reader(state_, topic, type_name, qos);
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

}  // namespace

std::unique_ptr<RawParticipant> make_participant(std::shared_ptr<ParticipantState> state) {
  return std::make_unique<FastParticipant>(std::move(state));
}

// The DDS Security plugins and the enclave's files (docs/security.md), as participant
// properties. Fast DDS ignores an XML profile it did not load, so security is configured here
// in code, and then checked on the created participant (security_active).
void add_security_properties(dds::DomainParticipantQos& qos, const std::string& dir) {
#if HAVE_SECURITY
  auto file = [&dir](const char* name) { return "file://" + dir + "/" + name; };
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file(enclave::identity_ca));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(enclave::identity_certificate));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file(enclave::private_key));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file(enclave::permissions_ca));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file(enclave::governance));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file(enclave::permissions));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
#else
  (void)qos;
  throw BusError("DDS Security was asked for (" + dir + ") but this Fast DDS library was built without it");
#endif
}

// Every statistics topic of Fast DDS 2.9 (fastdds/statistics/topic_names.hpp), by the names
// the "fastdds.statistics" property takes.
const char* const kStatisticsTopics =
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

}  // namespace tandem::bus::fastdds
