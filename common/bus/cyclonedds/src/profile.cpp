// Choosing the Cyclone configuration for a participant.
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "cyclone_backend.hpp"
#include "embedded_profiles.hpp"

namespace tandem::bus::cyclonedds {

namespace {

void replace_all(std::string& text, const std::string& from, const std::string& to) {
  for (std::size_t pos = text.find(from); pos != std::string::npos; pos = text.find(from, pos + to.size())) {
    text.replace(pos, from.size(), to);
  }
}

// Values go into XML attributes: accept what addresses, host names and interface names are
// made of and nothing that could close the attribute or inject elements.
void check_token(const std::string& what, const std::string& value) {
  static const std::regex token("[A-Za-z0-9._:%-]+");
  if (!std::regex_match(value, token)) {
    throw BusError(what + ": value '" + value +
                   "' is not an address or interface name: expected letters, digits and . _ : % -");
  }
}

bool looks_like_ip_address(const std::string& value) {
  static const std::regex ipv4("[0-9]{1,3}(\\.[0-9]{1,3}){3}");
  return std::regex_match(value, ipv4) || value.find(':') != std::string::npos;
}

std::string lan_xml(const ParticipantConfig& config) {
  std::string xml = kLanProfileTemplateXml;
  std::string interface = "autodetermine=\"true\"";
  if (!config.lan_interface.empty()) {
    check_token("lan_interface", config.lan_interface);
    interface = (looks_like_ip_address(config.lan_interface) ? "address=\"" : "name=\"") +
                config.lan_interface + "\"";
  }
  std::string peers;
  // Each peer is an IPv4 address: the bus checked it (Participant::create), for both vendors.
  for (const auto& peer : config.lan_peers) {
    peers += "\n        <Peer address=\"" + peer + "\"/>";
  }
  replace_all(xml, "{{INTERFACE}}", interface);
  // Multicast discovery only when nobody told us whom to talk to: with explicit peers,
  // multicast would only reach machines nobody asked for.
  replace_all(xml, "{{ALLOW_MULTICAST}}", config.lan_peers.empty() ? "true" : "false");
  replace_all(xml, "{{PEERS}}", peers);
  return xml;
}

std::string read_profile_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw BusError("profile_file '" + path +
                   "': cannot open it (no such file or not readable): expected a Cyclone DDS XML "
                   "configuration file");
  }
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A Cyclone file written for another domain id would silently not apply to this one, and the
// participant would then run with vendor defaults (multicast on every interface).
void check_domain_ids(const std::string& xml, const std::string& path, int domain_id) {
  static const std::regex domain_tag("<Domain\\s+id\\s*=\\s*\"([^\"]*)\"");
  bool any_tag = false;
  std::string ids;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), domain_tag); it != std::sregex_iterator(); ++it) {
    any_tag = true;
    const std::string id = (*it)[1];
    if (id == "any" || id == std::to_string(domain_id)) return;
    ids += (ids.empty() ? "" : ", ") + id;
  }
  if (any_tag) {
    throw BusError("profile_file '" + path + "' configures domain id(s) " + ids +
                   " but the participant is on domain " + std::to_string(domain_id) +
                   ": expected <Domain id=\"any\"> or id=\"" + std::to_string(domain_id) + "\"");
  }
}

// ParticipantConfig::participant_lease_ms: Cyclone announces the lease of
// Discovery/LeaseDuration, and sends its SPDP announcement every min(80 % of the lease,
// Discovery/SPDPInterval); one late announcement would end a short lease, hence the interval.
std::string with_participant_lease(std::string xml, int lease_ms, const std::string& source) {
  if (lease_ms <= 0) return xml;   // negative: refused by Participant::create
  if (xml.find("<LeaseDuration") != std::string::npos || xml.find("<SPDPInterval") != std::string::npos) {
    throw BusError(source + " sets Discovery/LeaseDuration or Discovery/SPDPInterval, and a participant lease of " +
                   std::to_string(lease_ms) + " ms is asked for too (control.standby.participant_lease_ms): expected one of them");
  }
  const std::string settings = "<LeaseDuration>" + std::to_string(lease_ms) + "ms</LeaseDuration><SPDPInterval>" +
                               std::to_string(participant_announcement_ms(lease_ms)) + "ms</SPDPInterval>";
  static const std::regex discovery("<Discovery\\s*>");
  static const std::regex domain("<Domain\\b[^>]*>");
  std::smatch m;
  if (std::regex_search(xml, m, discovery)) {
    xml.insert(static_cast<std::size_t>(m.position(0) + m.length(0)), settings);
  } else if (std::regex_search(xml, m, domain)) {
    xml.insert(static_cast<std::size_t>(m.position(0) + m.length(0)), "<Discovery>" + settings + "</Discovery>");
  } else {
    throw BusError(source + " has no <Domain> element to set the participant lease in: expected a Cyclone DDS "
                   "configuration (<CycloneDDS><Domain id=\"any\">...)");
  }
  return xml;
}

std::string base_config_xml(const ParticipantConfig& config, int domain_id, std::string* source) {
  if (config.network_profile != "localhost" && config.network_profile != "lan") {
    throw BusError("unknown network_profile '" + config.network_profile +
                   "': expected localhost or lan");
  }
  if (!config.profile_file.empty()) {
    std::string xml = read_profile_file(config.profile_file);
    check_domain_ids(xml, config.profile_file, domain_id);
    *source = "profile_file '" + config.profile_file + "'";
    return xml;
  }
  if (config.network_profile == "lan") {
    *source = "the built-in lan profile (deploy/cyclone/lan.xml)";
    return lan_xml(config);
  }
  *source = "the built-in localhost profile (deploy/cyclone/localhost.xml)";
  return kLocalhostProfileXml;
}

}  // namespace

std::string build_config_xml(const ParticipantConfig& config, int domain_id, std::string* source) {
  if (config.transport == "shm") {
    throw BusError("transport shm: Cyclone DDS's shared memory (iceoryx and its iox-roudi daemon) is not integrated "
                   "yet: expected udp");
  }
  std::string xml = base_config_xml(config, domain_id, source);
  return with_participant_lease(std::move(xml), config.participant_lease_ms, *source);
}

}  // namespace tandem::bus::cyclonedds
