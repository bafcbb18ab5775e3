// The vendor-neutral bus interface that each DDS backend plugin implements.
//
// Application code does not use this header directly: it uses bus.hpp (typed writers and
// readers over the project's own message structs, tandem::msg::*). A backend is a shared
// library (libtandem_bus_fastdds.so, libtandem_bus_cyclonedds.so) loaded with dlopen when a
// process creates its first participant, so a process maps only the vendor it runs on, like
// ROS 2's rmw implementations. Samples cross this interface as `const void*` pointing to the
// tandem::msg struct named by the type name (e.g. "tandem::PlantState"); each backend converts
// to and from its generated type with code generated from the IDL.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace tandem::bus {

using Duration = std::chrono::nanoseconds;

/// Every failure of the bus (bad vendor, plugin not found, entity creation failed, profile not
/// loaded, security not active...) is a BusError with a message a user can act on.
class BusError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Reliability { best_effort, reliable };
enum class Durability { volatile_, transient_local };
enum class Ownership { shared, exclusive };

struct Qos {
  Reliability reliability = Reliability::reliable;
  Durability durability = Durability::volatile_;
  int history_depth = 1;                        // KEEP_LAST depth
  Duration deadline = Duration::zero();         // zero: no deadline
  Duration liveliness_lease = Duration::zero(); // zero: infinite (AUTOMATIC kind otherwise)
  Ownership ownership = Ownership::shared;
  int32_t ownership_strength = 0;               // writers only, with exclusive ownership
};

struct ParticipantConfig {
  int domain_id = 0;
  std::string name;                   // participant name, e.g. the service name
  std::string network_profile = "localhost";   // "localhost" (default) or "lan"
  /// Vendor XML profile to load. Empty: the backend's built-in profile for network_profile
  /// (loopback-only for "localhost"). The backend must fail (BusError) if it cannot be loaded.
  std::string profile_file;
  /// For the "lan" profile: interface address to bind (empty: the backend decides) and
  /// unicast peers (may be empty: multicast discovery on that interface).
  std::string lan_interface;
  std::vector<std::string> lan_peers;
  /// DDS Security: the enclave directory of this participant's identity in a Tandem keystore
  /// (KEYSTORE/enclaves/NAME, files in security.hpp); empty: no security. Participant::create
  /// refuses to return a participant on which security is not then active.
  std::string security_dir;
  /// Keep a view of the domain from DDS built-in discovery (RawParticipant::discovery()).
  /// Fast DDS only reports discovery to a listener installed when the participant is created,
  /// so a participant that wants the view must say so up front; Cyclone ignores it.
  bool track_discovery = false;
  /// Fast DDS only: switch on every Fast DDS statistics topic (_fastdds_statistics_*) of this
  /// participant. Cyclone has no statistics topics and ignores it.
  bool fast_statistics = false;
  /// The lease this participant announces in its SPDP announcements, in ms: a remote
  /// participant that hears nothing from it for that long removes it and its endpoints (which
  /// is when a Fast DDS reader gives up an EXCLUSIVE owner that died). The participant then
  /// announces itself every lease / 3. 0: the profile's (Fast DDS 20 s, Cyclone DDS 10 s).
  /// Hot standby sets it (control.standby.participant_lease_ms); otherwise 0. Participant::create
  /// refuses a negative one.
  int participant_lease_ms = 0;
  /// "udp" (default): UDP on the profile's interface only. "shm": the vendor's same-host
  /// shared-memory transport as well (host-local, nothing more leaves the machine), for the
  /// peers that share it; the others (another vendor) still meet over UDP. A backend without
  /// one refuses "shm" (BusError), and Participant::create refuses any other value.
  std::string transport = "udp";
};

/// The announcement period for a participant lease (ParticipantConfig::participant_lease_ms):
/// three announcements per lease, so that two lost or late ones in a row do not end it (each
/// announcement goes to every discovery port probed, so more cost CPU in every participant).
inline int participant_announcement_ms(int lease_ms) { return lease_ms / 3 > 0 ? lease_ms / 3 : 1; }

/// What DDS built-in discovery says about the domain (the SPDP/SEDP data every vendor sends).
enum class EndpointKind { writer, reader };

struct DiscoveredParticipant {
  std::string guid;         // 32 hex digits: GUID prefix (12 bytes) + entity id
  /// RTPS vendor id (0x010f eProsima Fast DDS, 0x0110 Eclipse Cyclone DDS, ...): from the
  /// participant's announced vendor id where the backend exposes it, else from the first two
  /// bytes of the GUID prefix (RTPS 2.3, 8.2.4.2, which both vendors follow).
  uint16_t vendor_id = 0;
  std::string name;         // ENTITY_NAME QoS; may be empty
  std::string user_data;    // USER_DATA QoS as bytes; Tandem puts "tandem;name=..;pid=..;host=..;vendor=.."
  bool local = false;       // the participant asking
};

struct DiscoveredEndpoint {
  std::string guid;
  std::string participant_guid;
  EndpointKind kind = EndpointKind::writer;
  std::string topic;
  std::string type_name;
  Reliability reliability = Reliability::best_effort;
  Durability durability = Durability::volatile_;
};

struct DiscoverySnapshot {
  std::vector<DiscoveredParticipant> participants;
  std::vector<DiscoveredEndpoint> endpoints;
};

struct SampleInfo {
  int64_t source_timestamp_ns = 0;    // DDS source timestamp
  int64_t reception_ns = 0;           // CLOCK_REALTIME when taken
};

struct ReaderStatus {
  int matched_writers = 0;
  int alive_writers = 0;
  uint64_t deadline_missed = 0;       // total count
  uint64_t liveliness_changes = 0;    // alive -> not alive transitions (total)
  uint64_t samples_lost = 0;
};

struct WriterStatus {
  int matched_readers = 0;
  uint64_t deadline_missed = 0;
};

class RawWriter {
 public:
  virtual ~RawWriter() = default;
  /// Publish the tandem::msg struct pointed to (of this writer's type).
  virtual void write(const void* sample) = 0;
  virtual WriterStatus status() const = 0;
  /// Block until at least `count` readers are matched or the timeout passes.
  virtual bool wait_for_readers(int count, Duration timeout) = 0;
  /// Change the EXCLUSIVE ownership strength of this live writer (OWNERSHIP_STRENGTH is a
  /// changeable policy); matched readers learn it through discovery. Throws BusError if the
  /// middleware refuses.
  virtual void set_ownership_strength(int32_t strength) = 0;
};

class RawReader {
 public:
  virtual ~RawReader() = default;
  /// Take one sample if there is one (non-blocking); fills the tandem::msg struct pointed to.
  virtual bool take(void* sample, SampleInfo* info) = 0;
  /// Take one sample as the middleware holds it serialized (non-blocking): the CDR bytes with
  /// their 4-byte encapsulation header, as they came off the wire, without decoding them.
  virtual bool take_serialized(std::vector<std::uint8_t>& bytes, SampleInfo* info) = 0;
  /// Block until data is available or the timeout passes; true if data is available.
  virtual bool wait(Duration timeout) = 0;
  /// Call `callback` on the middleware's thread whenever data becomes available; the callback
  /// takes the samples. Set before data flows; set at most once; not used together with wait().
  virtual void set_on_data(std::function<void()> callback) = 0;
  virtual ReaderStatus status() const = 0;
  /// Block until at least `count` writers are matched or the timeout passes.
  virtual bool wait_for_writers(int count, Duration timeout) = 0;
};

class RawParticipant {
 public:
  virtual ~RawParticipant() = default;
  virtual std::unique_ptr<RawWriter> create_writer(const std::string& topic,
                                                   const std::string& type_name, const Qos& qos) = 0;
  virtual std::unique_ptr<RawReader> create_reader(const std::string& topic,
                                                   const std::string& type_name, const Qos& qos) = 0;
  /// True when DDS Security (authentication, access control, crypto) is active on this
  /// participant. Used to refuse to run when security was asked for but is not on.
  virtual bool security_active() const = 0;
  /// Every participant and endpoint of the domain that discovery currently knows (this
  /// participant included, marked local). Throws BusError if the backend cannot tell.
  virtual DiscoverySnapshot discovery() {
    throw BusError("this bus backend does not report DDS discovery");
  }
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string vendor() const = 0;            // "fastdds" or "cyclonedds"
  virtual std::string library_version() const = 0;   // e.g. "Fast DDS 2.9.1"
  virtual std::unique_ptr<RawParticipant> create_participant(const ParticipantConfig& config) = 0;
};

}  // namespace tandem::bus

/// Entry point every backend plugin exports. Returns a new backend; the caller owns it.
extern "C" tandem::bus::Backend* tandem_bus_create_backend();
