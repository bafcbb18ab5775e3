// The domain as Fast DDS's built-in discovery reports it, kept for RawParticipant::discovery().
// Fast DDS 2.9 has no built-in topic readers: discovery reaches the application only through
// the DomainParticipantListener installed when the participant is created.
#pragma once

#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <map>
#include <mutex>
#include <string>

#include "tandem/bus/backend.hpp"

namespace tandem::bus::fastdds {

class DiscoveryListener final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;

  /// `self`: the GUID of the participant that owns this listener (marked local).
  DiscoverySnapshot snapshot(const std::string& self) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, DiscoveredParticipant> participants_;
  std::map<std::string, DiscoveredEndpoint> endpoints_;
};

/// 32 lowercase hex digits.
std::string guid_text(const eprosima::fastrtps::rtps::GUID_t& guid);

}  // namespace tandem::bus::fastdds
