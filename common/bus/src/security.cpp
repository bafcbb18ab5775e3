// Enclave check (security.hpp).
#include "tandem/bus/security.hpp"

#include <fstream>

#include "tandem/bus/backend.hpp"

namespace tandem::bus {

void check_enclave(const std::string& dir) {
  for (const char* name : enclave::kAll) {
    const std::string path = dir + "/" + name;
    std::ifstream in(path);
    if (!in) {
      throw BusError("DDS Security: " + path +
                     " is missing or not readable: expected an enclave made by 'tandem keystore "
                     "add-service' (identity, key, permissions, CA and governance)");
    }
  }
}

}  // namespace tandem::bus
