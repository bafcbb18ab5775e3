// The LAN network file (--lan-config): which interface DDS uses and, for networks without
// multicast, the unicast peers to discover. Same schema machinery as parameters and scenarios.
#include <arpa/inet.h>

#include <string>

#include "schema.hpp"
#include "tandem/config/config.hpp"

namespace tandem::config {

using namespace detail;

namespace {

/// An IPv4 address in dotted form: peers are addresses, never names (no resolver on a LAN
/// of embedded computers, and a name would hide which machine is meant).
Codec<std::string> ipv4() {
  Codec<std::string> codec;
  codec.expected = "an IPv4 address such as 192.168.1.20";
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path, const YAML::Node& node,
                                            const std::string&) {
    in_addr addr{};
    if (!node.IsScalar() || inet_pton(AF_INET, node.Scalar().c_str(), &addr) != 1) {
      fail_value(ctx, path, node, "is not an IPv4 address", expected);
    }
    return node.Scalar();
  };
  codec.emit = [](const std::string& value) { return YAML::Node(value); };
  return codec;
}

/// An interface name (as `ip link` shows it) or its IPv4 address.
Codec<std::string> interface_name() {
  Codec<std::string> codec;
  codec.expected = "an interface name (e.g. eth0) or its IPv4 address";
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path, const YAML::Node& node,
                                            const std::string&) {
    static const std::string allowed =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-:@";
    if (!node.IsScalar() || node.Scalar().empty() || node.Scalar().size() > 39 ||
        node.Scalar().find_first_not_of(allowed) != std::string::npos) {
      fail_value(ctx, path, node, "is not an interface name or address", expected);
    }
    return node.Scalar();
  };
  codec.emit = [](const std::string& value) { return YAML::Node(value); };
  return codec;
}

const Table<LanConfig>& lan_table() {
  static const Table<LanConfig> table{
      field("interface", &LanConfig::interface, interface_name(), true),
      field("peers", &LanConfig::peers,
            list(ipv4(), 0, 1000, "a list of IPv4 addresses (empty: multicast discovery)")),
  };
  return table;
}

}  // namespace

LanConfig load_lan_config(const std::filesystem::path& file) {
  const Context ctx{file.string(), nullptr, false};
  LanConfig config;
  overlay(ctx, "", load_yaml_file(file), lan_table(), config);
  return config;
}

LanConfig lan_config_from_yaml(std::string_view yaml_text, std::string_view source) {
  const std::string name(source);
  const Context ctx{name, nullptr, false};
  LanConfig config;
  overlay(ctx, "", parse_yaml(yaml_text, name), lan_table(), config);
  return config;
}

}  // namespace tandem::config
