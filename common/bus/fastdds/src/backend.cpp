// The Fast DDS 2.9 implementation of the bus backend interface (backend.hpp), on the DDS API
// (eprosima::fastdds::dds). Samples are converted between tandem::msg structs and fastddsgen's
// types with the code emit_fastdds.py generates from the IDL. By concern, as the Cyclone
// backend: qos.cpp (the QoS mapping), participant_ids.cpp, participant_state.cpp (topics and
// types), writer.cpp, reader.cpp, participant.cpp (security properties, statistics, user data),
// profiles.cpp (the transport profiles), discovery.cpp; this file: the backend and its factory.
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <chrono>

#include "fast_backend.hpp"
#include "profiles.hpp"

namespace tandem::bus::fastdds {
namespace {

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
    return make_participant(std::move(state));
  }
};

}  // namespace
}  // namespace tandem::bus::fastdds

extern "C" __attribute__((visibility("default"))) tandem::bus::Backend* tandem_bus_create_backend() {
  return new tandem::bus::fastdds::FastBackend();
}
