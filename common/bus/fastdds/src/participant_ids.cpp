// Participant ids (and so the participant's ports), chosen per process.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <set>

#include "fast_backend.hpp"

namespace tandem::bus::fastdds {

namespace {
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

}  // namespace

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

}  // namespace tandem::bus::fastdds
