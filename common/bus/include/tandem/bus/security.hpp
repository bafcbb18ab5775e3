// The vendor-neutral side of DDS Security: what an enclave directory must hold, and why the
// vendor may have refused it. The vendors do the security; this only makes their refusals
// say something a user can act on (their own messages are a log line on stderr at best).
#pragma once

#include <string>
#include <vector>

namespace tandem::bus {

/// The files a participant loads from its enclave directory (tandem keystore's layout).
inline const std::vector<std::string>& enclave_files() {
  static const std::vector<std::string> files = {"identity_ca.cert.pem", "cert.pem", "key.pem",
                                                 "permissions_ca.cert.pem", "governance.p7s",
                                                 "permissions.p7s"};
  return files;
}

/// BusError naming the first file of enclave_files() that `dir` lacks or cannot be read.
void check_enclave(const std::string& dir);

/// Problems found in the enclave's files, one sentence each: an identity certificate that
/// expired, is not yet valid or is not signed by the identity CA; a permissions grant whose
/// validity ended or has not begun. Empty if none is found.
std::vector<std::string> diagnose_enclave(const std::string& dir);

}  // namespace tandem::bus
