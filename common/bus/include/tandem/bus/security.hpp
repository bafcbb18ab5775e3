// The vendor-neutral side of DDS Security: what an enclave directory must hold. The vendors do
// the security; why one refused an enclave (an expired certificate, a grant out of its
// validity) is `tandem keystore check`'s to say, which reads the certificates.
#pragma once

#include <string>

#include "tandem/bus/enclave_files.hpp"   // enclave::kAll: the files (common/bus/enclave_files.txt)

namespace tandem::bus {

/// BusError naming the first file of enclave::kAll that `dir` lacks or cannot be read.
void check_enclave(const std::string& dir);

}  // namespace tandem::bus
