// Turning a ParticipantConfig into a Fast DDS participant QoS through an XML profile, and
// refusing any result that could put DDS traffic where it was not asked for.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <string>

#include "tandem/bus/backend.hpp"

namespace tandem::bus::fastdds {

/// The participant QoS for `config`: config.profile_file's default participant profile if
/// given, else the built-in profile for config.network_profile ("localhost": deploy/fast/
/// localhost.xml, "lan": deploy/fast/lan.xml filled from lan_interface/lan_peers). Throws
/// BusError if the profile does not load or the QoS does not keep to the network profile.
eprosima::fastdds::dds::DomainParticipantQos participant_qos(const ParticipantConfig& config);

/// Throws BusError unless `qos` sends only through UDPv4 transports whitelisted to exactly
/// `address` with the built-in transports off. `what` names the profile in the message.
void require_only_interface(const eprosima::fastdds::dds::DomainParticipantQos& qos,
                            const std::string& address, const std::string& what);

}  // namespace tandem::bus::fastdds
