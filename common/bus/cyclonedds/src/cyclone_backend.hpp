// Internals of the Cyclone DDS backend, shared by its translation units.
#pragma once

#include <dds/dds.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "tandem/bus/backend.hpp"
#include "type_table.hpp"

namespace tandem::bus::cyclonedds {

/// Throws BusError("<what>: <Cyclone's name for rc>").
[[noreturn]] void fail(const std::string& what, dds_return_t rc);

/// The Cyclone configuration (XML text) for a participant configuration: the embedded
/// localhost profile, the LAN template filled in, or the content of config.profile_file.
/// `source` is set to a description of where it came from, for error messages.
std::string build_config_xml(const ParticipantConfig& config, int domain_id, std::string* source);

/// tandem::bus::Qos -> a new dds_qos_t (caller deletes). `for_writer` adds ownership strength.
dds_qos_t* make_qos(const Qos& qos, bool for_writer, const std::string& topic);

/// What a participant's writers and readers share: the participant entity and its topics.
/// Writers and readers hold it by shared_ptr, so the participant outlives them whatever order
/// the application destroys things in.
class ParticipantCore {
 public:
  ParticipantCore(dds_entity_t participant, int domain_id, std::string name, std::string security_hint = {})
      : participant_(participant), domain_id_(domain_id), name_(std::move(name)),
        security_hint_(std::move(security_hint)) {}
  ~ParticipantCore();
  ParticipantCore(const ParticipantCore&) = delete;
  ParticipantCore& operator=(const ParticipantCore&) = delete;

  dds_entity_t participant() const { return participant_; }
  int domain_id() const { return domain_id_; }
  /// Appended to endpoint creation errors when DDS Security is on (access control refuses
  /// topics the permissions do not grant); empty otherwise.
  const std::string& security_hint() const { return security_hint_; }
  /// The topic (name, type), created on first use.
  dds_entity_t topic(const std::string& name, const CycloneType& type);

 private:
  dds_entity_t participant_;
  int domain_id_;
  std::string name_;
  std::string security_hint_;
  std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, dds_entity_t> topics_;
};

std::unique_ptr<RawWriter> make_writer(std::shared_ptr<ParticipantCore> core, const std::string& topic,
                                       const CycloneType& type, const Qos& qos);
std::unique_ptr<RawReader> make_reader(std::shared_ptr<ParticipantCore> core, const std::string& topic,
                                       const CycloneType& type, const Qos& qos);

/// Readers of the DCPSParticipant/DCPSPublication/DCPSSubscription built-in topics of a
/// participant, for RawParticipant::discovery().
class DiscoveryReaders {
 public:
  explicit DiscoveryReaders(dds_entity_t participant);
  ~DiscoveryReaders();
  DiscoveryReaders(const DiscoveryReaders&) = delete;
  DiscoveryReaders& operator=(const DiscoveryReaders&) = delete;
  DiscoverySnapshot snapshot();

 private:
  dds_entity_t participant_;
  dds_entity_t readers_[3] = {0, 0, 0};
};

/// Process-wide: one Cyclone domain per domain id, shared by every participant of the process
/// on that id and deleted with the last of them.
dds_entity_t acquire_domain(int domain_id, const std::string& xml, const std::string& source);
void release_domain(int domain_id);

}  // namespace tandem::bus::cyclonedds
