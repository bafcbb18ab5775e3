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
  for (const auto& peer : config.lan_peers) {
    check_token("lan_peers", peer);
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

}  // namespace

std::string build_config_xml(const ParticipantConfig& config, int domain_id, std::string* source) {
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

}  // namespace tandem::bus::cyclonedds
