// What a service's body works with (ServiceContext): its parameters and scenario, logging,
// the bus participant, publishers that stamp headers, validated subscriptions, readiness, the
// heartbeat, failsafe reports, hot standby; and restart with state (read_last).
#pragma once

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tandem/bus/bus.hpp"
#include "tandem/chain/transition.hpp"
#include "tandem/config/deployment.hpp"
#include "tandem/control/params.hpp"
#include "tandem/control/scenario.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/runtime/scheduling.hpp"
#include "tandem/runtime/standby_watch.hpp"
#include "tandem/runtime/topics.hpp"
#include "tandem/runtime/validate.hpp"

#include "tandem/runtime/options.hpp"

namespace tandem::runtime {

class ServiceContext;

template <class T>
class Publisher {
 public:
  Publisher() = default;
  Publisher(bus::Writer<T>* writer, std::atomic<uint64_t>* out, StandbyWatch* watch = nullptr)
      : writer_(writer), out_(out), watch_(watch) {}
  /// Stamps seq and source time, then writes.
  void publish(T& sample) {
    sample.header.seq = ++seq_;
    sample.header.stamp_ns = wall_clock_ns();
    if (watch_) watch_->own(sample.header.step, sample.header.stamp_ns);
    writer_->write(sample);
    out_->fetch_add(1, std::memory_order_relaxed);
  }

 private:
  bus::Writer<T>* writer_ = nullptr;
  std::atomic<uint64_t>* out_ = nullptr;
  StandbyWatch* watch_ = nullptr;
  uint64_t seq_ = 0;
};

/// What a service's options and files resolve to, checked, before anything starts: the
/// parameters, the scenario, the mode, the scheduling request, the vendor and the participant's
/// configuration. resolve_setup throws on the first problem (ConfigError, invalid_argument,
/// BusError: exit code 2); `--check` stops there (tandem run checks every service so, before
/// it starts any).
struct ServiceSetup {
  control::Params params;
  config::Deployment deployment;   // control.standby (hot standby)
  control::Scenario scenario;
  Mode mode = Mode::lockstep;
  bool backup = false;             // --role backup
  int32_t ownership_strength = 100;   // --ownership-strength, or 50 for a backup
  SchedulingRequest scheduling;
  bus::Vendor vendor = bus::Vendor::cyclonedds;
  NetworkSettings network;
  bus::ParticipantConfig participant;
  std::vector<std::string> warnings;   // for the service's log
};
ServiceSetup resolve_setup(const std::string& kind, const std::string& name, const ServiceOptions& o);

class ServiceContext {
 public:
  ServiceContext(std::string service_kind, const ServiceOptions& options);
  ~ServiceContext();
  ServiceContext(const ServiceContext&) = delete;
  ServiceContext& operator=(const ServiceContext&) = delete;

  const std::string& name() const { return name_; }
  const control::Params& params() const { return params_; }
  /// The deployment's settings of the same file (hot standby): the runtime's, not the control's.
  const config::Deployment& deployment() const { return deployment_; }
  /// The scenario given with --scenario; throws if the service takes none.
  const control::Scenario& scenario() const;
  Mode mode() const { return mode_; }
  /// Hot standby: this instance is a backup (--role backup), and its writers' strength.
  bool backup() const { return backup_; }
  int32_t ownership_strength() const { return strength_; }
  /// Hot standby takeover (a lockstep backup whose chain stands still, StandbyRepublisher):
  /// raises the ownership strength of every writer on a standby topic to
  /// control.standby.takeover_strength, so that every consumer's reader takes this instance's
  /// samples whatever its vendor. Call it without the service's mutex (the middleware may be
  /// waiting for it). False if this instance had already taken over. Throws
  /// bus::BusError if the middleware refuses the change.
  bool take_over_standby();
  /// Hot standby, a backup with the takeover on: its primary has not delivered the newest step
  /// this instance published, on its first standby topic (StandbyWatch). False otherwise.
  bool standby_primary_behind() const { return standby_watch_ && standby_watch_->primary_behind(); }

  double peer_timeout_s() const { return peer_timeout_s_; }
  spdlog::logger& log() { return *logger_; }
  bus::Participant& participant() { return *participant_; }

  /// A writer on `topic` that must see `expected_readers` readers before the service is ready.
  /// With a recorder in the system ($TANDEM_RECORDER names it), every writer also waits for
  /// its reader, so that the recording holds the first samples too, and a reliable writer keeps
  /// kRecordedHistoryDepth samples: the recorder is outside the lockstep loop and may fall
  /// behind for a while (a descheduled process), which a history of 64 would not cover.
  static constexpr int kRecordedHistoryDepth = 4096;
  template <class T>
  Publisher<T> publisher(const std::string& topic, int expected_readers) {
    bus::Qos qos = qos_for(topic, mode_, params_.control.rate_hz);
    if (extra_readers_ > 0 && qos.reliability == bus::Reliability::reliable && qos.durability == bus::Durability::volatile_) {
      qos.history_depth = std::max(qos.history_depth, kRecordedHistoryDepth);
    }
    if (standby_ownership() && is_standby_topic(topic)) qos = standby_writer_qos(qos, deployment_.standby.liveliness_lease_ms, strength_);
    auto writer = std::make_shared<bus::Writer<T>>(participant_->writer<T>(topic, qos));
    endpoints_.push_back({topic, expected_readers + extra_readers_, writer->raw(), nullptr, writer});
    return Publisher<T>(writer.get(), &samples_out_, watch_standby_topic<T>(topic));
  }

  /// A reader on `topic` that must see `expected_writers` writers before the service is ready.
  /// `handler(sample, info)` runs on the middleware's thread for every sample that passes
  /// validation; the others are counted as rejected and logged (rate-limited). On a standby
  /// topic each step reaches `handler` at most once per instance: a sample of a step already
  /// delivered (the new owner's copy after a failover, a backup's repeat) is dropped and
  /// counted as a standby repeat, not as rejected.
  template <class T, class Handler>
  void subscribe(const std::string& topic, int expected_writers, Handler handler) {
    auto reader = std::make_shared<bus::Reader<T>>(
        participant_->reader<T>(topic, qos_for(topic, mode_, params_.control.rate_hz)));
    endpoints_.push_back({topic, expected_writers, nullptr, reader->raw(), reader});
    const bool once_per_step = standby_ownership() && is_standby_topic(topic);
    reader->on_sample([this, topic, once_per_step, delivered = std::map<int, long long>{},
                       handler = std::move(handler)](const T& sample, const bus::SampleInfo& info) mutable {
      samples_in_.fetch_add(1, std::memory_order_relaxed);
      if (auto bad = first_non_finite(sample)) {
        reject(topic, *bad);
        return;
      }
      if (auto bad = first_out_of_bounds(sample)) {
        reject(topic, *bad);
        return;
      }
      if (once_per_step) {
        // The middleware calls one reader's callback from one thread at a time.
        auto [it, first] = delivered.try_emplace(instance_of(sample), sample.header.step);
        if (!first && sample.header.step <= it->second) {
          standby_repeats_.fetch_add(1, std::memory_order_relaxed);
          return;
        }
        it->second = sample.header.step;
      }
      // An exception must never escape into the middleware's thread.
      try {
        handler(sample, info);
      } catch (const std::exception& e) {
        reject(topic, std::string("handling failed: ") + e.what());
      }
    });
  }

  /// A reader on `topic` with the caller's QoS whose handler gets every sample exactly as it
  /// arrived: not validated and not passed through the fault plan (the recorder keeps what was
  /// published). Counts for wait_ready() like subscribe().
  template <class T, class Handler>
  void subscribe_raw(const std::string& topic, int expected_writers, const bus::Qos& qos, Handler handler) {
    auto reader = std::make_shared<bus::Reader<T>>(participant_->reader<T>(topic, qos));
    endpoints_.push_back({topic, expected_writers, nullptr, reader->raw(), reader});
    bus::RawReader* raw = reader->raw();
    raw->set_on_data([this, raw, handler = std::move(handler)]() mutable {
      T sample;
      bus::SampleInfo info;
      while (raw->take(&sample, &info)) {
        samples_in_.fetch_add(1, std::memory_order_relaxed);
        try {
          handler(sample, info);
        } catch (const std::exception& e) {
          logger_->error("handling a sample failed: {}", e.what());
        }
      }
    });
  }

  /// A reader of T's topic whose handler gets each sample's serialized bytes as they came off
  /// the wire (bus::RawReader::take_serialized), undecoded: the recorder's. No faults, no
  /// validation, as subscribe_raw.
  template <class T, class Handler>
  void subscribe_serialized(const std::string& topic, int expected_writers, const bus::Qos& qos, Handler handler) {
    auto reader = std::make_shared<bus::Reader<T>>(participant_->reader<T>(topic, qos));
    endpoints_.push_back({topic, expected_writers, nullptr, reader->raw(), reader});
    bus::RawReader* raw = reader->raw();
    raw->set_on_data([this, raw, handler = std::move(handler)]() mutable {
      std::vector<std::uint8_t> bytes;
      bus::SampleInfo info;
      while (raw->take_serialized(bytes, &info)) {
        samples_in_.fetch_add(1, std::memory_order_relaxed);
        try {
          handler(std::move(bytes), info);
        } catch (const std::exception& e) {
          logger_->error("handling a sample failed: {}", e.what());
        }
        bytes = {};
      }
    });
  }

  /// Publish a failsafe transition on tandem/status and log it.
  void report_transition(const chain::Transition& t);

  /// Count and log a rejected sample (also for service-specific checks).
  void reject(const std::string& topic, const std::string& reason);

  /// Blocks until every endpoint has its expected peers; then the heartbeat says ready.
  /// Throws PeerTimeout naming the topic after --peer-timeout-s, or returns false on stop.
  bool wait_ready();
  /// Blocks until a stop is requested (signal or request_stop) or the timeout passes.
  bool wait_for_stop(std::chrono::nanoseconds timeout = std::chrono::hours(24 * 365));
  bool stop_requested() const { return stop_.load(); }
  void request_stop();

  void set_state(ServiceState state) { state_.store(static_cast<uint8_t>(state)); }
  void set_mode_text(const std::string& text);
  void set_detail(const std::string& text);
  uint64_t samples_rejected() const { return samples_rejected_.load(); }
  /// The scheduling this process got (read back from the kernel when it was applied).
  const SchedulingOutcome& scheduling() const { return scheduling_; }
  uint64_t standby_repeats() const { return standby_repeats_.load(); }

 private:
  ServiceContext(std::string service_kind, const ServiceOptions& options, ServiceSetup setup);
  struct Endpoint {
    std::string topic;
    int expected_peers;
    bus::RawWriter* writer;
    bus::RawReader* reader;
    std::shared_ptr<void> owner;
  };
  void heartbeat_loop();
  void publish_heartbeat();
  /// The instance a sample belongs to on a keyed standby topic (allocation: its UAV).
  template <class T>
  static int instance_of(const T& sample) {
    if constexpr (requires { sample.uav_id; }) {
      return static_cast<int>(sample.uav_id);
    } else {
      return 0;
    }
  }

  std::string kind_;
  std::string name_;
  Mode mode_;
  bool backup_;
  int32_t strength_;
  double peer_timeout_s_;
  control::Params params_;
  config::Deployment deployment_;
  SchedulingOutcome scheduling_;
  std::optional<control::Scenario> scenario_;
  std::shared_ptr<spdlog::logger> logger_;
  std::optional<bus::Participant> participant_;
  std::vector<Endpoint> endpoints_;
  std::optional<bus::Writer<msg::Heartbeat>> heartbeat_writer_;
  std::optional<bus::Writer<msg::FailsafeStatus>> status_writer_;
  std::mutex status_mutex_;
  uint64_t status_seq_ = 0;
  std::atomic<uint64_t> samples_in_{0}, samples_out_{0}, samples_rejected_{0}, standby_repeats_{0};
  std::atomic<bool> took_over_{false};   // hot standby: this backup raised its strength
  /// Hot standby, a backup with the takeover on: its first standby topic watched by a reader
  /// like its consumers' (StandbyWatch); the samples are only looked at.
  std::unique_ptr<StandbyWatch> standby_watch_;
  std::unique_ptr<bus::RawReader> standby_watch_reader_;
  template <class T>
  StandbyWatch* watch_standby_topic(const std::string& topic) {
    if (!backup_ || !standby_ownership() || !is_standby_topic(topic) || standby_watch_ ||
        deployment_.standby.takeover_after_ms <= 0) {
      return nullptr;
    }
    standby_watch_ = std::make_unique<StandbyWatch>();
    standby_watch_reader_ = participant_->raw()->create_reader(topic, T::kTypeName, qos_for(topic, mode_, params_.control.rate_hz));
    standby_watch_reader_->set_on_data([raw = standby_watch_reader_.get(), watch = standby_watch_.get()] {
      T sample;
      while (raw->take(&sample, nullptr)) watch->seen(sample.header.step, sample.header.stamp_ns);
    });
    return standby_watch_.get();
  }
  std::atomic<uint8_t> state_{0};
  std::mutex text_mutex_;
  std::string mode_text_ = "normal";
  std::string detail_;
  uint64_t heartbeat_seq_ = 0;
  std::atomic<bool> stop_{false};
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  std::thread heartbeat_thread_;
  std::mutex reject_log_mutex_;
  std::map<std::string, std::chrono::steady_clock::time_point> last_reject_log_;   // per topic
  int extra_readers_ = 0;         // 1 when a recorder takes part ($TANDEM_RECORDER)
  bool faults_active_ = false;   // TANDEM_FAULTS has bus faults: their totals go in the heartbeat
};

/// Restart with state: the last sample a previous instance of this service left on a
/// TRANSIENT_LOCAL state topic (none on a first start). A restarted instance
/// ($TANDEM_RESTART_COUNT set by the runner) waits up to `restarted_wait` for it: discovery of a
/// new Fast DDS participant took up to 3 s here, and starting without the state in mid-flight
/// would be worse than waiting (its consumers hold meanwhile); any other start looks only for
/// `first_wait` (a state left by a crashed instance that no runner restarted). The
/// sample is validated like every other input; a bad one is rejected and not used.
bool restarted_by_runner();
template <class T>
std::optional<T> read_last(ServiceContext& ctx, const std::string& topic,
                           std::chrono::milliseconds first_wait = std::chrono::milliseconds(300),
                           std::chrono::milliseconds restarted_wait = std::chrono::milliseconds(10000)) {
  auto reader = ctx.participant().reader<T>(topic, qos_for(topic, ctx.mode(), ctx.params().control.rate_hz));
  T sample{};
  const bool restarted = restarted_by_runner();
  const auto wait = restarted ? restarted_wait : first_wait;
  if (!reader.wait(wait) || !reader.take(sample)) {
    if (restarted) ctx.log().warn("restarted, but no previous state on {} within {} ms: starting fresh", topic, wait.count());
    return std::nullopt;
  }
  if (auto bad = first_non_finite(sample)) {
    ctx.reject(topic, *bad);
    return std::nullopt;
  }
  if (auto bad = first_out_of_bounds(sample)) {
    ctx.reject(topic, *bad);
    return std::nullopt;
  }
  return sample;
}

}  // namespace tandem::runtime
