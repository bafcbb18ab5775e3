#include "profiles.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <algorithm>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>

#include "embedded_profiles.hpp"

namespace tandem::bus::fastdds {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastdds::rtps::SharedMemTransportDescriptor;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;

namespace {

// Fast DDS refuses to load a profile name twice, and loaded profiles live as long as the
// process: every profile source is loaded once and its QoS kept here.
std::mutex g_mutex;
std::map<std::string, dds::DomainParticipantQos> g_loaded;  // by profile source
int g_lan_instances = 0;

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (auto pos = text.find(from); pos != std::string::npos; pos = text.find(from, pos + to.size())) {
    text.replace(pos, from.size(), to);
  }
  return text;
}

dds::DomainParticipantQos qos_from_string(const std::string& xml, const std::string& profile,
                                          const std::string& what) {
  auto* factory = dds::DomainParticipantFactory::get_instance();
  // Fast DDS logs XML errors and goes on with defaults; the return code is all that tells.
  if (factory->load_XML_profiles_string(xml.c_str(), xml.size()) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw BusError("Fast DDS could not load " + what + ": expected a valid Fast DDS XML profile");
  }
  dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(profile, qos) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw BusError("Fast DDS has no participant profile '" + profile + "' after loading " + what);
  }
  return qos;
}

const dds::DomainParticipantQos& localhost_qos() {
  const std::string key = "builtin:localhost";
  if (auto it = g_loaded.find(key); it != g_loaded.end()) return it->second;
  const std::string what = "the built-in localhost profile (deploy/fast/localhost.xml)";
  auto qos = qos_from_string(fastdds_profiles::kLocalhostXml, "tandem_localhost", what);
  require_only_interface(qos, "127.0.0.1", what);
  return g_loaded.emplace(key, std::move(qos)).first->second;
}

// The profile_name of the <participant> element marked is_default_profile="true", or "".
std::string default_participant_profile(std::string xml) {
  xml = std::regex_replace(xml, std::regex("<!--[\\s\\S]*?-->"), "");
  static const std::regex participant("<participant\\b([^>]*)>");
  static const std::regex is_default("is_default_profile\\s*=\\s*\"true\"");
  static const std::regex name("profile_name\\s*=\\s*\"([^\"]*)\"");
  for (std::sregex_iterator it(xml.begin(), xml.end(), participant), end; it != end; ++it) {
    const std::string attributes = (*it)[1];
    std::smatch m;
    if (std::regex_search(attributes, is_default) && std::regex_search(attributes, m, name)) {
      return m[1];
    }
  }
  return "";
}

// The file's participant profile marked is_default_profile="true".
const dds::DomainParticipantQos& file_qos(const std::string& path) {
  std::error_code ec;
  const auto canonical = std::filesystem::canonical(path, ec);
  if (ec || !std::filesystem::is_regular_file(canonical)) {
    throw BusError("Fast DDS profile file '" + path + "' does not exist or is not a file: expected "
                   "the path of a Fast DDS XML profile");
  }
  const std::string key = "file:" + canonical.string();
  if (auto it = g_loaded.find(key); it != g_loaded.end()) return it->second;

  std::ifstream in(canonical);
  std::stringstream text;
  text << in.rdbuf();
  // deploy/fast/localhost.xml itself: the built-in profile (loading it again under the same
  // profile names would fail).
  if (text.str() == fastdds_profiles::kLocalhostXml) return localhost_qos();
  const std::string profile = default_participant_profile(text.str());
  if (profile.empty()) {
    throw BusError("Fast DDS profile file '" + path + "' has no <participant> profile marked "
                   "is_default_profile=\"true\": expected one, it is the profile Tandem uses");
  }
  auto* factory = dds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(canonical.string()) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw BusError("Fast DDS could not load profile file '" + path +
                   "': expected a valid Fast DDS XML profile (see the Fast DDS log above)");
  }
  // By name rather than through the factory's default QoS: that one keeps the first default
  // profile loaded in the process (ours), so a second file would silently not apply.
  dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(profile, qos) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    throw BusError("Fast DDS has no participant profile '" + profile + "' after loading '" + path +
                   "': expected the file to define it");
  }
  return g_loaded.emplace(key, std::move(qos)).first->second;
}

bool is_ipv4(const std::string& text) {
  in_addr addr{};
  return inet_pton(AF_INET, text.c_str(), &addr) == 1;
}

// lan_interface is an IPv4 address or an interface name; empty: the first interface that is
// up, not loopback and has an IPv4 address.
std::string lan_address(const std::string& lan_interface) {
  if (!lan_interface.empty() && is_ipv4(lan_interface)) return lan_interface;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) throw BusError("lan profile: cannot list the network interfaces");
  std::string found;
  for (ifaddrs* it = list; it && found.empty(); it = it->ifa_next) {
    if (!it->ifa_addr || it->ifa_addr->sa_family != AF_INET) continue;
    const bool wanted = lan_interface.empty()
                            ? ((it->ifa_flags & IFF_UP) && !(it->ifa_flags & IFF_LOOPBACK))
                            : lan_interface == it->ifa_name;
    if (!wanted) continue;
    char buf[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(it->ifa_addr)->sin_addr, buf, sizeof buf);
    found = buf;
  }
  freeifaddrs(list);
  if (found.empty()) {
    throw BusError("lan profile: interface '" + lan_interface +
                   "' has no IPv4 address: expected an IPv4 address or the name of an interface "
                   "with one" + (lan_interface.empty() ? " (none found that is up and not loopback)" : ""));
  }
  return found;
}

dds::DomainParticipantQos lan_qos(const ParticipantConfig& config) {
  const std::string address = lan_address(config.lan_interface);
  std::string discovery;
  if (!config.lan_peers.empty()) {
    discovery = "<initialPeersList>";
    // Each peer is an IPv4 address: the bus checked it (Participant::create), for both vendors.
    for (const auto& peer : config.lan_peers) {
      discovery += "<locator><udpv4><address>" + peer + "</address></udpv4></locator>";
    }
    // A unicast metatraffic locator keeps Fast DDS from adding its multicast one.
    discovery += "</initialPeersList><metatrafficUnicastLocatorList><locator><udpv4><address>" +
                 address + "</address></udpv4></locator></metatrafficUnicastLocatorList>";
  }
  const std::string instance = "_" + std::to_string(++g_lan_instances);
  std::string xml = fastdds_profiles::kLanXml;
  xml = replace_all(xml, "@TANDEM_INSTANCE@", instance);
  xml = replace_all(xml, "@TANDEM_LAN_ADDRESS@", address);
  xml = replace_all(xml, "<!--@TANDEM_LAN_DISCOVERY@-->", discovery);
  const std::string what = "the lan profile (deploy/fast/lan.xml) for " + address;
  auto qos = qos_from_string(xml, "tandem_lan" + instance, what);
  require_only_interface(qos, address, what);
  return qos;
}

}  // namespace

void require_only_interface(const dds::DomainParticipantQos& qos, const std::string& address,
                            const std::string& what) {
  const auto& transport = qos.transport();
  if (transport.use_builtin_transports) {
    throw BusError(what + " leaves Fast DDS's built-in transports on (UDP on every interface "
                   "and shared memory): expected useBuiltinTransports false");
  }
  if (transport.user_transports.empty()) {
    throw BusError(what + " defines no transport: expected one UDPv4 transport for " + address);
  }
  for (const auto& descriptor : transport.user_transports) {
    // Shared memory reaches only processes on this host.
    if (std::dynamic_pointer_cast<SharedMemTransportDescriptor>(descriptor)) continue;
    auto udp = std::dynamic_pointer_cast<UDPv4TransportDescriptor>(descriptor);
    if (!udp) {
      throw BusError(what + " uses a transport other than UDPv4: expected only UDPv4 on " + address);
    }
    if (udp->interfaceWhiteList.size() != 1 || udp->interfaceWhiteList.front() != address) {
      std::string list;
      for (const auto& a : udp->interfaceWhiteList) list += (list.empty() ? "" : ",") + a;
      throw BusError(what + " whitelists interfaces [" + list + "]: expected exactly [" +
                     address + "]");
    }
  }
  if (address == "127.0.0.1") {
    const auto& peers = qos.wire_protocol().builtin.initialPeersList;
    if (peers.empty()) {
      throw BusError(what + " has no initial peers: expected 127.0.0.1");
    }
    for (const Locator_t& peer : peers) {
      if (!IPLocator::isLocal(peer)) {
        throw BusError(what + " has initial peer " + IPLocator::ip_to_string(peer) +
                       ": expected only 127.0.0.1");
      }
    }
  }
}

dds::DomainParticipantQos participant_qos(const ParticipantConfig& config) {
  std::lock_guard lock(g_mutex);
  if (config.network_profile != "localhost" && config.network_profile != "lan") {
    throw BusError("unknown network_profile '" + config.network_profile +
                   "': expected localhost or lan");
  }
  dds::DomainParticipantQos qos;
  if (!config.profile_file.empty()) {
    qos = file_qos(config.profile_file);
    // Asking for localhost with a custom file still means loopback only.
    if (config.network_profile == "localhost") {
      require_only_interface(qos, "127.0.0.1", "profile file '" + config.profile_file + "'");
    }
  } else {
    qos = config.network_profile == "localhost" ? localhost_qos() : lan_qos(config);
  }
  const bool has_shm = std::any_of(qos.transport().user_transports.begin(), qos.transport().user_transports.end(),
                                   [](const auto& d) { return std::dynamic_pointer_cast<SharedMemTransportDescriptor>(d) != nullptr; });
  if (config.transport == "shm" && !has_shm) {
    // First, so that a peer that has both is reached through shared memory; UDP stays for the
    // peers that have not (another vendor, another host).
    auto& transports = qos.transport().user_transports;
    transports.insert(transports.begin(), std::make_shared<SharedMemTransportDescriptor>());
    // A pinned user-data locator list holds UDP only; without one, every transport announces
    // its own default locators (shared memory, and UDP on the whitelisted interface only).
    qos.wire_protocol().default_unicast_locator_list.clear();
  }
  return qos;
}

}  // namespace tandem::bus::fastdds
