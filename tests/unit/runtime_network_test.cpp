// The lan settings of a service: the --lan-config file, the options that override it, the
// environment a container passes, and every contradiction rejected with its source named.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <unistd.h>
#include <string>

#include "tandem/config/config.hpp"
#include "tandem/runtime/service.hpp"

namespace {

namespace fs = std::filesystem;
using tandem::config::ConfigError;
using tandem::config::lan_config_from_yaml;
using tandem::runtime::resolve_network;
using tandem::runtime::ServiceOptions;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

class Network : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* v : {"TANDEM_NETWORK_PROFILE", "TANDEM_LAN_CONFIG", "TANDEM_LAN_INTERFACE", "TANDEM_LAN_PEERS"}) {
      unsetenv(v);
    }
  }
  void TearDown() override { SetUp(); }
  fs::path write(const std::string& text) {
    const fs::path p = fs::temp_directory_path() / ("tandem-lan-" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(p) << text;
    files_.push_back(p);
    return p;
  }
  ~Network() override {
    for (const auto& f : files_) fs::remove(f);
  }
  std::vector<fs::path> files_;
};

TEST_F(Network, FileGivesInterfaceAndPeers) {
  const auto c = lan_config_from_yaml("interface: eth0\npeers: [198.18.0.10, 198.18.0.20]\n", "lan.yaml");
  EXPECT_EQ(c.interface, "eth0");
  EXPECT_EQ(c.peers, (std::vector<std::string>{"198.18.0.10", "198.18.0.20"}));
  EXPECT_TRUE(lan_config_from_yaml("interface: 10.0.0.2\n", "lan.yaml").peers.empty());
}

TEST_F(Network, FileRejectsBadValuesNamingThem) {
  EXPECT_EQ(error_of([] { lan_config_from_yaml("peers: [10.0.0.1]\n", "lan.yaml"); }),
            "lan.yaml: missing key 'interface': expected an interface name (e.g. eth0) or its IPv4 address");
  const std::string bad_peer = error_of([] { lan_config_from_yaml("interface: eth0\npeers: [host-a]\n", "lan.yaml"); });
  EXPECT_NE(bad_peer.find("peers[0]"), std::string::npos) << bad_peer;
  EXPECT_NE(bad_peer.find("'host-a'"), std::string::npos) << bad_peer;
  EXPECT_NE(bad_peer.find("expected an IPv4 address"), std::string::npos) << bad_peer;
  const std::string unknown = error_of([] { lan_config_from_yaml("interface: eth0\npeer: [10.0.0.1]\n", "lan.yaml"); });
  EXPECT_NE(unknown.find("peer"), std::string::npos) << unknown;
  EXPECT_THROW(lan_config_from_yaml("interface: 'eth0\"/><x'\n", "lan.yaml"), ConfigError);
}

TEST_F(Network, LocalhostIsTheDefault) {
  EXPECT_EQ(resolve_network(ServiceOptions{}).profile, "localhost");
  EXPECT_EQ(resolve_network(ServiceOptions{}).describe(), "localhost");
}

TEST_F(Network, OptionsOverrideTheFile) {
  ServiceOptions o;
  o.network_profile = "lan";
  o.lan_config_file = write("interface: eth0\npeers: [198.18.0.10]\n").string();
  auto n = resolve_network(o);
  EXPECT_EQ(n.lan_interface, "eth0");
  EXPECT_EQ(n.lan_peers, (std::vector<std::string>{"198.18.0.10"}));
  o.lan_interface = "198.18.0.31";
  o.lan_peers = {"198.18.0.20,198.18.0.40", "198.18.0.50"};
  n = resolve_network(o);
  EXPECT_EQ(n.lan_interface, "198.18.0.31");
  EXPECT_EQ(n.lan_peers, (std::vector<std::string>{"198.18.0.20", "198.18.0.40", "198.18.0.50"}));
  EXPECT_EQ(n.describe(), "lan on 198.18.0.31, peers 198.18.0.20 198.18.0.40 198.18.0.50");
}

TEST_F(Network, EnvironmentIsTheFallback) {
  setenv("TANDEM_NETWORK_PROFILE", "lan", 1);
  setenv("TANDEM_LAN_INTERFACE", "eth0", 1);
  auto n = resolve_network(ServiceOptions{});
  EXPECT_EQ(n.profile, "lan");
  EXPECT_EQ(n.lan_interface, "eth0");
  EXPECT_TRUE(n.lan_peers.empty());
  EXPECT_EQ(n.describe(), "lan on eth0, multicast discovery");
  ServiceOptions o;
  o.network_profile = "localhost";   // the option wins over the variable
  unsetenv("TANDEM_LAN_INTERFACE");
  EXPECT_EQ(resolve_network(o).profile, "localhost");
}

TEST_F(Network, ContradictionsAreRejected) {
  ServiceOptions o;
  o.lan_interface = "eth0";
  EXPECT_EQ(error_of([&] { resolve_network(o); }),
            "--lan-interface is set but the network profile is localhost: expected "
            "--network-profile lan (or no lan settings)");
  ServiceOptions lan;
  lan.network_profile = "lan";
  EXPECT_NE(error_of([&] { resolve_network(lan); }).find("needs an interface"), std::string::npos);
  lan.network_profile = "wifi";
  EXPECT_EQ(error_of([&] { resolve_network(lan); }), "--network-profile 'wifi': expected localhost or lan");
  setenv("TANDEM_NETWORK_PROFILE", "wan", 1);
  EXPECT_EQ(error_of([] { resolve_network(ServiceOptions{}); }), "TANDEM_NETWORK_PROFILE 'wan': expected localhost or lan");
  unsetenv("TANDEM_NETWORK_PROFILE");
  ServiceOptions missing;
  missing.network_profile = "lan";
  missing.lan_config_file = "/nonexistent/lan.yaml";
  EXPECT_NE(error_of([&] { resolve_network(missing); }).find("/nonexistent/lan.yaml"), std::string::npos);
}

}  // namespace
