// The Cyclone DDS backend: plugin entry point, domains and participants.
#include <dds/version.h>
#include <unistd.h>

#include <climits>
#include <map>
#include <memory>
#include <mutex>
#include <regex>
#include <string>

#include "cyclone_backend.hpp"

namespace tandem::bus::cyclonedds {

void fail(const std::string& what, dds_return_t rc) {
  throw BusError(what + ": " + dds_strretcode(rc));
}

// ---------------------------------------------------------------------------------------------
// Domains. Cyclone has one configuration per domain instance in a process: the first
// participant on a domain id creates it with its configuration, later ones on the same id join
// it (and get that configuration, whatever they asked for).

namespace {

struct DomainEntry {
  dds_entity_t handle = 0;   // 0: the domain existed before us and is not ours to delete
  int users = 0;
};

std::mutex& domain_mutex() {
  static std::mutex m;
  return m;
}

std::map<int, DomainEntry>& domains() {
  static std::map<int, DomainEntry> d;
  return d;
}

}  // namespace

dds_entity_t acquire_domain(int domain_id, const std::string& xml, const std::string& source) {
  std::lock_guard lock(domain_mutex());
  auto& entry = domains()[domain_id];
  if (entry.users == 0) {
    const dds_entity_t handle = dds_create_domain(static_cast<dds_domainid_t>(domain_id), xml.c_str());
    if (handle == DDS_RETCODE_PRECONDITION_NOT_MET) {
      entry.handle = 0;
    } else if (handle < 0) {
      domains().erase(domain_id);
      throw BusError("Cyclone DDS rejected the configuration from " + source + " for domain " +
                     std::to_string(domain_id) + ": " + dds_strretcode(handle) +
                     " (Cyclone logs the offending element on stderr)");
    } else {
      entry.handle = handle;
    }
  }
  ++entry.users;
  return entry.handle;
}

void release_domain(int domain_id) {
  std::lock_guard lock(domain_mutex());
  auto it = domains().find(domain_id);
  if (it == domains().end()) return;
  if (--it->second.users > 0) return;
  if (it->second.handle > 0) dds_delete(it->second.handle);
  domains().erase(it);
}

// ---------------------------------------------------------------------------------------------

ParticipantCore::~ParticipantCore() {
  // Deletes the topics (and anything else left) with it.
  dds_delete(participant_);
  release_domain(domain_id_);
}

dds_entity_t ParticipantCore::topic(const std::string& name, const CycloneType& type) {
  std::lock_guard lock(mutex_);
  const auto key = std::make_pair(name, std::string(type.type_name));
  if (auto it = topics_.find(key); it != topics_.end()) return it->second;
  // Cyclone's rule (the DDS specification's TOPICNAME plus '/'); checked here to say why,
  // since Cyclone only answers "bad parameter". Fast DDS is laxer: a name valid here works on both.
  static const std::regex valid_name("[A-Za-z_/][A-Za-z0-9_/]*");
  if (!std::regex_match(name, valid_name)) {
    throw BusError("topic name '" + name +
                   "' is not valid for Cyclone DDS: expected letters, digits, '_' and '/' only, "
                   "not starting with a digit (e.g. tandem/ft_raw)");
  }
  const dds_entity_t t = dds_create_topic(participant_, type.desc, name.c_str(), nullptr, nullptr);
  if (t < 0) {
    fail("cannot create topic '" + name + "' of type " + type.type_name + " on participant '" + name_ +
             "' (a topic name carries one type)",
         t);
  }
  topics_.emplace(key, t);
  return t;
}

namespace {

std::string host_name() {
  char buf[HOST_NAME_MAX + 1] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

class CycloneParticipant final : public RawParticipant {
 public:
  explicit CycloneParticipant(std::shared_ptr<ParticipantCore> core) : core_(std::move(core)) {}

  std::unique_ptr<RawWriter> create_writer(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_writer(core_, topic, lookup(type_name, topic), qos);
  }
  std::unique_ptr<RawReader> create_reader(const std::string& topic, const std::string& type_name,
                                           const Qos& qos) override {
    return make_reader(core_, topic, lookup(type_name, topic), qos);
  }
  bool security_active() const override { return false; }

  DiscoverySnapshot discovery() override {
    std::lock_guard lock(discovery_mutex_);
    // Created on first use: Cyclone's built-in topics hold what is already known.
    if (!discovery_) discovery_ = std::make_unique<DiscoveryReaders>(core_->participant());
    return discovery_->snapshot();
  }

 private:
  static const CycloneType& lookup(const std::string& type_name, const std::string& topic) {
    const CycloneType* type = find_type(type_name);
    if (!type) {
      throw BusError("topic '" + topic + "': unknown message type '" + type_name +
                     "': expected one of the IDL types (" + known_type_names() + ")");
    }
    return *type;
  }

  std::shared_ptr<ParticipantCore> core_;
  std::mutex discovery_mutex_;
  // Declared after core_, so deleted before the participant.
  std::unique_ptr<DiscoveryReaders> discovery_;
};

class CycloneBackend final : public Backend {
 public:
  std::string vendor() const override { return "cyclonedds"; }
  std::string library_version() const override { return std::string("Cyclone DDS ") + DDS_VERSION; }

  std::unique_ptr<RawParticipant> create_participant(const ParticipantConfig& config) override {
    if (!config.security_dir.empty()) {
      throw BusError("DDS Security is not available in this build of the Cyclone DDS backend yet");
    }
    const int domain_id = config.domain_id;
    // 232 is the highest id whose ports fit the default port mapping (7400 + 250 * id + ...).
    if (domain_id < 0 || domain_id > 232) {
      throw BusError("domain_id " + std::to_string(domain_id) + ": expected 0..232");
    }
    std::string source;
    const std::string xml = build_config_xml(config, domain_id, &source);
    acquire_domain(domain_id, xml, source);

    dds_qos_t* qos = dds_create_qos();
    if (!config.name.empty()) dds_qset_entity_name(qos, config.name.c_str());
    // Read back by the monitor from the DCPSParticipant built-in topic, on either vendor.
    const std::string user_data = "tandem;name=" + config.name + ";pid=" + std::to_string(getpid()) +
                                  ";host=" + host_name() + ";vendor=cyclonedds";
    dds_qset_userdata(qos, user_data.data(), user_data.size());
    const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain_id), qos, nullptr);
    dds_delete_qos(qos);
    if (participant < 0) {
      release_domain(domain_id);
      fail("cannot create the Cyclone DDS participant '" + config.name + "' on domain " +
               std::to_string(domain_id),
           participant);
    }
    return std::make_unique<CycloneParticipant>(
        std::make_shared<ParticipantCore>(participant, domain_id, config.name));
  }
};

}  // namespace

}  // namespace tandem::bus::cyclonedds

extern "C" __attribute__((visibility("default"))) tandem::bus::Backend* tandem_bus_create_backend() {
  return new tandem::bus::cyclonedds::CycloneBackend();
}
