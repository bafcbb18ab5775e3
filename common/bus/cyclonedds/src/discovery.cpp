// RawParticipant::discovery() on Cyclone DDS: the DCPSParticipant, DCPSPublication and
// DCPSSubscription built-in topics. Cyclone keeps them for the whole domain (its own entities
// included), so readers created at any time see everything known at that moment.
#include <cstdio>
#include <vector>

#include "cyclone_backend.hpp"

namespace tandem::bus::cyclonedds {

namespace {

std::string guid_text(const dds_guid_t& guid) {
  std::string out;
  char byte[3];
  for (auto b : guid.v) {
    std::snprintf(byte, sizeof byte, "%02x", b);
    out += byte;
  }
  return out;
}

std::string entity_name(const dds_qos_t* qos) {
  char* name = nullptr;
  if (!qos || !dds_qget_entity_name(qos, &name) || !name) return {};
  std::string out(name);
  dds_free(name);
  return out;
}

std::string user_data(const dds_qos_t* qos) {
  void* value = nullptr;
  size_t size = 0;
  if (!qos || !dds_qget_userdata(qos, &value, &size) || !value) return {};
  std::string out(static_cast<const char*>(value), size);
  dds_free(value);
  return out;
}

// Every alive instance of a built-in topic, read (not taken: the next snapshot needs them too).
template <class Sample, class Visit>
void read_alive(dds_entity_t reader, Visit visit) {
  constexpr int kMax = 4096;
  std::vector<void*> samples(kMax, nullptr);
  std::vector<dds_sample_info_t> infos(kMax);
  const dds_return_t n = dds_read_mask(reader, samples.data(), infos.data(), kMax, kMax,
                                       DDS_ANY_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ALIVE_INSTANCE_STATE);
  if (n < 0) fail("cannot read a Cyclone DDS built-in discovery topic", n);
  for (dds_return_t i = 0; i < n; ++i) {
    if (infos[static_cast<size_t>(i)].valid_data) visit(*static_cast<const Sample*>(samples[static_cast<size_t>(i)]));
  }
  dds_return_loan(reader, samples.data(), n);
}

}  // namespace

DiscoveryReaders::DiscoveryReaders(dds_entity_t participant) : participant_(participant) {
  const dds_entity_t topics[3] = {DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, DDS_BUILTIN_TOPIC_DCPSPUBLICATION,
                                  DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION};
  for (int i = 0; i < 3; ++i) {
    readers_[i] = dds_create_reader(participant, topics[i], nullptr, nullptr);
    if (readers_[i] < 0) fail("cannot create a Cyclone DDS built-in discovery reader", readers_[i]);
  }
}

DiscoveryReaders::~DiscoveryReaders() {
  for (auto r : readers_) {
    if (r > 0) dds_delete(r);
  }
}

DiscoverySnapshot DiscoveryReaders::snapshot() {
  dds_guid_t self_guid{};
  std::string self;
  if (dds_get_guid(participant_, &self_guid) == DDS_RETCODE_OK) self = guid_text(self_guid);

  DiscoverySnapshot s;
  read_alive<dds_builtintopic_participant_t>(readers_[0], [&](const dds_builtintopic_participant_t& p) {
    DiscoveredParticipant d;
    d.guid = guid_text(p.key);
    // Cyclone 0.10 does not expose the announced vendor id; both vendors put it in the first
    // two bytes of the GUID prefix.
    d.vendor_id = static_cast<uint16_t>((p.key.v[0] << 8) | p.key.v[1]);
    d.name = entity_name(p.qos);
    d.user_data = user_data(p.qos);
    d.local = d.guid == self;
    s.participants.push_back(std::move(d));
  });
  for (int i = 1; i < 3; ++i) {
    read_alive<dds_builtintopic_endpoint_t>(readers_[i], [&](const dds_builtintopic_endpoint_t& e) {
      DiscoveredEndpoint d;
      d.guid = guid_text(e.key);
      d.participant_guid = guid_text(e.participant_key);
      d.kind = i == 1 ? EndpointKind::writer : EndpointKind::reader;
      d.topic = e.topic_name ? e.topic_name : "";
      d.type_name = e.type_name ? e.type_name : "";
      dds_reliability_kind_t reliability = DDS_RELIABILITY_BEST_EFFORT;
      dds_duration_t blocking = 0;
      if (e.qos && dds_qget_reliability(e.qos, &reliability, &blocking)) {
        d.reliability = reliability == DDS_RELIABILITY_RELIABLE ? Reliability::reliable : Reliability::best_effort;
      }
      dds_durability_kind_t durability = DDS_DURABILITY_VOLATILE;
      if (e.qos && dds_qget_durability(e.qos, &durability)) {
        d.durability = durability == DDS_DURABILITY_VOLATILE ? Durability::volatile_ : Durability::transient_local;
      }
      s.endpoints.push_back(std::move(d));
    });
  }
  return s;
}

}  // namespace tandem::bus::cyclonedds
