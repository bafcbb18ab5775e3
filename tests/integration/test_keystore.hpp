// A small DDS Security keystore for the bus tests, made once per test process with the real
// `tandem keystore` (openssl): a CA, the governance, and the enclave "bus-secure" allowed to
// publish and subscribe test/secure only.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace tandem::test {

// Removes the keystore's directory when the test process exits.
struct TempDir {
  std::filesystem::path path;
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

inline const std::string& test_keystore() {
  static TempDir temp{std::filesystem::temp_directory_path() / ("tandem-bus-keystore-" + std::to_string(getpid()))};
  static const std::string dir = [] {
    const std::filesystem::path& root = temp.path;
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root);
    const auto compose = root / "compose.yaml";
    std::ofstream(compose) << "services:\n  bus-secure:\n    command: [none]\n"
                              "    x-tandem: {publishes: [test/secure], subscribes: [test/secure]}\n";
    const std::string tandem = std::string(TANDEM_TEST_BIN_DIR) + "/../bin/tandem";
    const std::string cmd = tandem + " keystore create " + (root / "ks").string() + " --compose " +
                            compose.string() + " > /dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("could not make a test keystore: " + cmd);
    return (root / "ks").string();
  }();
  return dir;
}

}  // namespace tandem::test
