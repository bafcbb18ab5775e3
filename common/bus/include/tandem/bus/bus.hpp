// Tandem's publish/subscribe API: one participant per process, typed writers and readers over
// step-stamped sample types (sample.hpp; the IDL's structs, tandem::msg::*, are the ones the
// vendor plugins convert), on the DDS vendor chosen at run time. The bus itself includes no
// application type.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tandem/bus/backend.hpp"
#include "tandem/bus/faults.hpp"

namespace tandem::bus {

enum class Vendor { fastdds, cyclonedds };

/// "fastdds" / "cyclonedds" -> Vendor; anything else -> BusError naming the value and the
/// accepted ones.
Vendor parse_vendor(std::string_view name);
std::string_view to_string(Vendor vendor);
/// The vendor of this process: the flag if given, else $TANDEM_DDS, else cyclonedds.
Vendor resolve_vendor(const std::optional<std::string>& flag);

/// The DDS domain of this process: $TANDEM_DOMAIN_ID if set (0..232), else `fallback`.
int resolve_domain_id(int fallback = 0);

template <class T>
class Writer {
 public:
  Writer() = default;
  explicit Writer(std::unique_ptr<RawWriter> raw) : raw_(std::move(raw)) {}
  void write(const T& sample) { raw_->write(&sample); }
  WriterStatus status() const { return raw_->status(); }
  bool wait_for_readers(int count, Duration timeout) { return raw_->wait_for_readers(count, timeout); }
  void set_ownership_strength(int32_t strength) { raw_->set_ownership_strength(strength); }
  RawWriter* raw() { return raw_.get(); }
  explicit operator bool() const { return static_cast<bool>(raw_); }

 private:
  std::unique_ptr<RawWriter> raw_;
};

template <class T>
class Reader {
 public:
  Reader() = default;
  /// `topic` selects the faults of the installed plan (faults.hpp) that on_sample applies.
  explicit Reader(std::unique_ptr<RawReader> raw, std::string topic = {})
      : topic_(std::move(topic)), raw_(std::move(raw)) {}
  Reader(Reader&&) noexcept = default;
  /// The old raw reader goes first, as in the destructor: its callback may still push into
  /// the old fault stage.
  Reader& operator=(Reader&& other) noexcept {
    if (this != &other) {
      raw_.reset();
      fault_stage_ = std::move(other.fault_stage_);
      raw_ = std::move(other.raw_);
      topic_ = std::move(other.topic_);
    }
    return *this;
  }
  /// Not decorated: faults apply to on_sample, the path services use.
  bool take(T& sample, SampleInfo* info = nullptr) { return raw_->take(&sample, info); }
  /// The next sample's serialized bytes as the middleware received them (RawReader::take_serialized).
  bool take_serialized(std::vector<std::uint8_t>& bytes, SampleInfo* info = nullptr) { return raw_->take_serialized(bytes, info); }
  bool wait(Duration timeout) { return raw_->wait(timeout); }
  /// Call `handler(sample, info)` for every sample, on the middleware's thread, or on the
  /// reader's delivery thread when the installed fault plan delays this topic.
  template <class Handler>
  void on_sample(Handler handler) {
    RawReader* raw = raw_.get();
    // Decided once here, so a reader without faults has the same per-sample path as before.
    if (auto faults = detail::faults_for_topic(topic_)) {
      auto stage = std::make_shared<detail::FaultStage<T, Handler>>(std::move(faults), std::move(handler));
      raw_->set_on_data([raw, s = stage.get()]() {
        T sample;
        SampleInfo info;
        while (raw->take(&sample, &info)) s->push(sample, info);
      });
      fault_stage_ = std::move(stage);
      return;
    }
    raw_->set_on_data([raw, handler = std::move(handler)]() mutable {
      T sample;
      SampleInfo info;
      while (raw->take(&sample, &info)) handler(sample, info);
    });
  }
  ReaderStatus status() const { return raw_->status(); }
  bool wait_for_writers(int count, Duration timeout) { return raw_->wait_for_writers(count, timeout); }
  RawReader* raw() { return raw_.get(); }
  const std::string& topic() const { return topic_; }
  explicit operator bool() const { return static_cast<bool>(raw_); }

 private:
  std::string topic_;
  // Declared before raw_ so that it is destroyed after it: once the raw reader is gone no
  // callback can push, and then the stage stops and joins its delivery thread.
  std::shared_ptr<void> fault_stage_;
  std::unique_ptr<RawReader> raw_;
};

/// BusError unless `topic` is a name both vendors take (DDS's TOPICNAME plus '/': letters,
/// digits, '_' and '/', not starting with a digit; Cyclone DDS refuses more than Fast DDS)
/// and `qos` keeps at least one sample.
void check_endpoint(const std::string& topic, const Qos& qos);

class Participant {
 public:
  /// Loads the vendor's backend plugin (once per process) and creates a participant.
  /// Throws BusError with the reason on failure.
  static Participant create(Vendor vendor, const ParticipantConfig& config);

  Vendor vendor() const { return vendor_; }
  std::string library_version() const;
  bool security_active() const { return raw_->security_active(); }

  /// A writer or reader of T on `topic`. Throws BusError for a topic name or a QoS that one
  /// of the vendors would refuse (check_endpoint), and for a topic this participant already
  /// uses with another type (Fast DDS refuses it, Cyclone DDS would create a second topic), so
  /// that what works on one vendor works on both.
  template <class T>
  Writer<T> writer(const std::string& topic, const Qos& qos) {
    claim_topic(topic, T::kTypeName, qos);
    return Writer<T>(raw_->create_writer(topic, T::kTypeName, qos));
  }
  template <class T>
  Reader<T> reader(const std::string& topic, const Qos& qos) {
    claim_topic(topic, T::kTypeName, qos);
    return Reader<T>(raw_->create_reader(topic, T::kTypeName, qos), topic);
  }
  /// The domain as DDS built-in discovery sees it (backend.hpp).
  DiscoverySnapshot discovery() { return raw_->discovery(); }
  RawParticipant* raw() { return raw_.get(); }

 private:
  Participant(Vendor vendor, std::shared_ptr<Backend> backend, std::unique_ptr<RawParticipant> raw)
      : vendor_(vendor), backend_(std::move(backend)), raw_(std::move(raw)) {}
  void claim_topic(const std::string& topic, const char* type_name, const Qos& qos);
  std::map<std::string, std::string> topic_types_;   // the type each topic of this participant carries
  Vendor vendor_;
  std::shared_ptr<Backend> backend_;
  std::unique_ptr<RawParticipant> raw_;
};

}  // namespace tandem::bus
