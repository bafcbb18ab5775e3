// Enclave checks and diagnosis (security.hpp). OpenSSL reads the certificates; the
// permissions document is read as the clear-signed S/MIME text the vendors load.
#include "tandem/bus/security.hpp"

#include <openssl/pem.h>
#include <openssl/x509.h>

#include <cstdio>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <memory>
#include <regex>
#include <sstream>

#include "tandem/bus/backend.hpp"

namespace tandem::bus {

namespace {

struct X509Deleter {
  void operator()(X509* x) const { X509_free(x); }
};
using X509Ptr = std::unique_ptr<X509, X509Deleter>;

X509Ptr read_certificate(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return nullptr;
  X509Ptr cert(PEM_read_X509(f, nullptr, nullptr, nullptr));
  std::fclose(f);
  return cert;
}

std::string asn1_time_text(const ASN1_TIME* t) {
  std::tm tm{};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return "(unreadable date)";
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// "2030-01-31T12:00:00Z" (the form tandem keystore writes; a trailing Z or none: UTC).
bool parse_utc(const std::string& text, std::time_t* out) {
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return false;
  *out = timegm(&tm);
  return true;
}

}  // namespace

void check_enclave(const std::string& dir) {
  for (const auto& name : enclave_files()) {
    const std::string path = dir + "/" + name;
    std::ifstream in(path);
    if (!in) {
      throw BusError("DDS Security: " + path +
                     " is missing or not readable: expected an enclave made by 'tandem keystore "
                     "add-service' (identity, key, permissions, CA and governance)");
    }
  }
}

std::vector<std::string> diagnose_enclave(const std::string& dir) {
  std::vector<std::string> problems;
  const std::string cert_path = dir + "/cert.pem";
  X509Ptr cert = read_certificate(cert_path);
  X509Ptr ca = read_certificate(dir + "/identity_ca.cert.pem");
  if (!cert) {
    problems.push_back("identity certificate " + cert_path + " is not a PEM X.509 certificate");
  } else {
    if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) < 0) {
      problems.push_back("identity certificate " + cert_path + " expired on " +
                         asn1_time_text(X509_get0_notAfter(cert.get())) +
                         ": issue a new one with 'tandem keystore add-service'");
    }
    if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) > 0) {
      problems.push_back("identity certificate " + cert_path + " is not valid before " +
                         asn1_time_text(X509_get0_notBefore(cert.get())));
    }
    if (ca) {
      EVP_PKEY* ca_key = X509_get0_pubkey(ca.get());
      if (!ca_key || X509_verify(cert.get(), ca_key) != 1) {
        problems.push_back("identity certificate " + cert_path +
                           " is not signed by the identity CA identity_ca.cert.pem (another "
                           "keystore's certificate?)");
      }
    }
  }
  const std::string perm_path = dir + "/permissions.p7s";
  const std::string perms = read_text(perm_path);
  static const std::regex not_before("<not_before>\\s*([^<\\s]+)\\s*</not_before>");
  static const std::regex not_after("<not_after>\\s*([^<\\s]+)\\s*</not_after>");
  const std::time_t now = std::time(nullptr);
  std::smatch m;
  std::time_t t = 0;
  if (std::regex_search(perms, m, not_after) && parse_utc(m[1], &t) && t < now) {
    problems.push_back("the permissions grant in " + perm_path + " ended on " + m[1].str() +
                       " (validity not_after): issue a new one with 'tandem keystore add-service'");
  }
  if (std::regex_search(perms, m, not_before) && parse_utc(m[1], &t) && t > now) {
    problems.push_back("the permissions grant in " + perm_path + " is not valid before " + m[1].str());
  }
  return problems;
}

}  // namespace tandem::bus
