// Fault injection in the bus: delay, drop and corrupt samples of a topic on the reader side,
// so that a fault is identical on both DDS vendors (the decorator sits above the plugin) and
// costs nothing when it is off (a reader without faults is wired exactly as before).
//
// A plan is parsed from the specs of the runner's --fault option (docs/fault-injection.md),
// installed once per process with install_fault_plan(), and applied by Reader<T>::on_sample to
// every reader of a topic the plan names. Windows are in simulated time, t = header.step * dt,
// so in lockstep the same samples are affected on every run and on every vendor.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <concepts>
#include <type_traits>
#include <vector>

#include "tandem/bus/backend.hpp"
#include "tandem/bus/sample.hpp"

namespace tandem::bus {

/// A fault spec that does not follow the grammar: the message names the spec, the part that is
/// wrong and the expected form.
class FaultSpecError : public BusError {
 public:
  using BusError::BusError;
};

/// delay/drop/corrupt act in the bus; kill/stop/restart (on a service) and netem/partition (on a
/// host's link, `tandem run --hosts`) are the runner's: accepted by the parser, ignored here.
enum class FaultKind { delay, drop, corrupt, kill, stop, restart, netem, partition };
std::string_view to_string(FaultKind kind);

struct FaultSpec {
  FaultKind kind = FaultKind::delay;
  /// Bus kinds: the full topic name ("tandem/rotor_cmd"); process kinds: the service name;
  /// link kinds: the host name.
  std::string target;
  double start_s = 0.0;                                          // T, simulated time
  double duration_s = std::numeric_limits<double>::infinity();   // D; delay, netem: from T on
  double delay_ms = 0.0;                                         // delay, netem: MS
  double fraction = 0.0;                                         // drop: P
  std::optional<double> jitter_ms;                               // netem: ,jitter=MS if given
  std::optional<double> loss_percent;                            // netem: ,loss=PCT if given
  bool immediate = false;  // "@now" or no "@T" (allowed by FaultParseOptions::allow_now); start_s 0
  std::string text;                                              // the spec as written

  bool acts_on_bus() const { return kind == FaultKind::delay || kind == FaultKind::drop || kind == FaultKind::corrupt; }
  bool acts_on_link() const { return kind == FaultKind::netem || kind == FaultKind::partition; }
  bool acts_on_process() const { return !acts_on_bus() && !acts_on_link(); }
  /// The spec with plain decimal numbers and no units, the topic in full: what TANDEM_FAULTS
  /// carries ("drop:tandem/state@1.5+2=0.25").
  std::string canonical() const;
};

struct FaultParseOptions {
  /// Accept "@now" or no "@T" at all ("kill:agent-1", "stop:agent-1+2"): immediately, for
  /// `tandem chaos`. Otherwise T is required.
  bool allow_now = false;
};

/// One spec: delay:TOPIC@T=MS | drop:TOPIC@T+D=P | corrupt:TOPIC@T+D | kill:SERVICE@T |
/// stop:SERVICE@T+D | restart:SERVICE@T | netem:HOST@T=MS[,jitter=MS][,loss=PCT] |
/// partition:HOST@T+D. T and D may end in "s", MS in "ms", PCT in "%". A TOPIC without '/' is
/// short for "tandem/TOPIC". Throws FaultSpecError.
FaultSpec parse_fault_spec(std::string_view spec, const FaultParseOptions& options = {});
/// Every form of the grammar, for usage messages.
std::string_view fault_grammar();
/// The first control step k whose time k * dt_s is >= t_s (the windows' rule); a huge step
/// for an infinite t_s.
int64_t fault_first_step(double t_s, double dt_s);

class FaultPlan {
 public:
  /// Specs separated by ';' (blank entries and surrounding spaces ignored). Throws FaultSpecError.
  static FaultPlan parse(std::string_view specs);
  /// $TANDEM_FAULTS (empty plan when unset or empty); drop decisions are seeded with
  /// $TANDEM_FAULTS_SEED (an unsigned integer, default 0).
  static FaultPlan from_env();

  void add(std::string_view spec) { specs_.push_back(parse_fault_spec(spec)); }
  const std::vector<FaultSpec>& specs() const { return specs_; }
  /// True when no spec acts on the bus (runner kinds only, or nothing).
  bool empty() const;
  /// The bus specs of one topic (full name).
  std::vector<FaultSpec> for_topic(const std::string& topic) const;
  /// "delay tandem/state from 1 s by 20 ms; drop ..." for the log.
  std::string describe() const;

  uint64_t seed = 0;

 private:
  std::vector<FaultSpec> specs_;
};

/// Injected faults, totals since the process started (or reset_fault_counters()).
struct FaultCounters {
  uint64_t dropped = 0;
  uint64_t corrupted = 0;
  uint64_t delayed = 0;
  bool operator==(const FaultCounters&) const = default;
};
FaultCounters fault_counters();
std::map<std::string, FaultCounters> fault_counters_by_topic();
void reset_fault_counters();

/// Makes `plan` the process's plan, with dt_s the control period (t = step * dt_s). Readers
/// take the plan when on_sample() is called, so install it before subscribing. Installing
/// again replaces the plan for readers set up afterwards. Throws FaultSpecError if dt_s is
/// not a positive finite number.
void install_fault_plan(const FaultPlan& plan, double dt_s);
/// No plan: readers set up afterwards are not decorated.
void clear_fault_plan();

/// How a corrupted sample's floating-point fields are replaced; rotates per corrupted sample.
enum class Corruption : uint8_t { nan = 0, pos_inf = 1, neg_inf = 2, huge = 3 };
/// Finite, so that only a bounds check catches it, and absurd for every field of every message.
inline constexpr double kCorruptHugeValue = 1e12;

constexpr double corruption_value(Corruption kind) {
  switch (kind) {
    case Corruption::nan: return std::numeric_limits<double>::quiet_NaN();
    case Corruption::pos_inf: return std::numeric_limits<double>::infinity();
    case Corruption::neg_inf: return -std::numeric_limits<double>::infinity();
    case Corruption::huge: break;
  }
  return kCorruptHugeValue;
}

namespace detail {

struct CounterCells {
  std::atomic<uint64_t> dropped{0}, corrupted{0}, delayed{0};
};

/// What happens to one sample.
struct FaultAction {
  bool drop = false;
  bool corrupt = false;
  Duration delay{0};
};

/// The compiled faults of one topic: windows as step ranges [begin, end), so a sample's fate
/// is decided with integer comparisons on header.step.
class TopicFaults {
 public:
  struct Window {
    int64_t begin_step, end_step;
    double fraction;   // drop only
  };
  struct Delay {
    int64_t from_step;
    Duration delay;
  };

  TopicFaults(std::string topic, const std::vector<FaultSpec>& specs, double dt_s, uint64_t seed,
              CounterCells* counters);

  const std::string& topic() const { return topic_; }
  bool has_delay() const { return !delays_.empty(); }
  /// `identity` distinguishes samples of the same step (seq, key); see sample_identity().
  FaultAction decide(int64_t step, uint64_t identity) const;
  /// The deterministic number in [0, 1) a drop decision compares with P.
  double drop_draw(int64_t step, uint64_t identity) const;
  CounterCells& counters() const { return *counters_; }

 private:
  std::string topic_;
  std::vector<Window> drops_, corrupts_;
  std::vector<Delay> delays_;
  uint64_t seed_;
  CounterCells* counters_;
};

/// The faults of `topic` under the installed plan, or nullptr (no plan, or none for the topic).
std::shared_ptr<const TopicFaults> faults_for_topic(const std::string& topic);
/// Compiles without installing (for tests of the decision logic).
std::shared_ptr<const TopicFaults> compile_topic_faults(const FaultPlan& plan, const std::string& topic, double dt_s);

uint64_t mix64(uint64_t x);

template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};

template <class T>
concept MutVisitable = requires(T& t) { t.visit([](const char*, auto&) {}); };

template <class T>
void corrupt_value(T& value, double replacement, std::size_t& count) {
  if constexpr (std::is_floating_point_v<T>) {
    value = static_cast<T>(replacement);
    ++count;
  } else if constexpr (is_std_array<T>::value) {
    for (auto& element : value) corrupt_value(element, replacement, count);
  } else if constexpr (StepHeader<T>) {
    // Left intact: the step places the sample in time, and a fault must not move it.
  } else if constexpr (MutVisitable<T>) {
    value.visit([&](const char*, auto& field) { corrupt_value(field, replacement, count); });
  }
}

template <class T>
uint64_t hash_value(const T& value) {
  if constexpr (std::is_integral_v<T>) {
    return static_cast<uint64_t>(value);
  } else if constexpr (std::is_same_v<T, std::string>) {
    uint64_t h = 1469598103934665603ull;   // FNV-1a
    for (unsigned char c : value) h = (h ^ c) * 1099511628211ull;
    return h;
  } else {
    return 0;
  }
}

}  // namespace detail

/// Replaces every floating-point field of `sample` (arrays and nested structs included, the
/// header excluded) with the value of `kind`; returns how many values it replaced.
template <StepStampedSample T>
std::size_t corrupt_sample(T& sample, Corruption kind) {
  const double replacement = corruption_value(kind);
  std::size_t count = 0;
  sample.visit([&](const char*, auto& field) { detail::corrupt_value(field, replacement, count); });
  return count;
}

/// Distinguishes the samples of one step: the writer's seq and, for keyed types, the key (the
/// first field: uav_id, sensor_id, service), so the instances of a keyed topic are dropped
/// independently.
template <StepStampedSample T>
uint64_t sample_identity(const T& sample) {
  uint64_t h = detail::mix64(sample.header.seq);
  if constexpr (T::kKeyed) {
    bool first = true;
    sample.visit([&](const char*, const auto& field) {
      if (first) h = detail::mix64(h ^ detail::hash_value(field));
      first = false;
    });
  }
  return h;
}

namespace detail {

/// The decorator of one reader: decides, corrupts, counts, and delivers now or through a
/// delivery thread that holds samples until they are due. The thread keeps arrival order (a
/// due time is never earlier than the previous one), so a queue ordered by due time is FIFO.
template <class T, class Handler>
class FaultStage {
 public:
  FaultStage(std::shared_ptr<const TopicFaults> faults, Handler handler)
      : faults_(std::move(faults)), handler_(std::move(handler)) {
    // Every sample of a topic with a delay goes through the thread, delayed or not: delivering
    // some inline would let them overtake queued ones and call the handler from two threads.
    if (faults_->has_delay()) thread_ = std::thread([this] { run(); });
  }
  FaultStage(const FaultStage&) = delete;
  FaultStage& operator=(const FaultStage&) = delete;
  /// Pending samples are discarded: the reader is gone.
  ~FaultStage() {
    if (thread_.joinable()) {
      {
        std::lock_guard lock(mutex_);
        stop_ = true;
      }
      cv_.notify_all();
      thread_.join();
    }
  }

  void push(T& sample, const SampleInfo& info) {
    const FaultAction action = faults_->decide(sample.header.step, sample_identity(sample));
    auto& counters = faults_->counters();
    if (action.drop) {
      counters.dropped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (action.corrupt) {
      const auto kind = static_cast<Corruption>(corrupted_.fetch_add(1, std::memory_order_relaxed) % 4);
      // A type without floating-point fields is left as it is and not counted.
      if (corrupt_sample(sample, kind) > 0) counters.corrupted.fetch_add(1, std::memory_order_relaxed);
    }
    if (!thread_.joinable()) {
      handler_(sample, info);
      return;
    }
    if (action.delay > Duration::zero()) counters.delayed.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex_);
      const auto due = std::max(std::chrono::steady_clock::now() + action.delay, last_due_);
      last_due_ = due;
      queue_.push_back({due, sample, info});
    }
    cv_.notify_one();
  }

 private:
  struct Item {
    std::chrono::steady_clock::time_point due;
    T sample;
    SampleInfo info;
  };

  void run() {
    std::unique_lock lock(mutex_);
    for (;;) {
      if (stop_) return;
      if (queue_.empty()) {
        cv_.wait(lock);
        continue;
      }
      if (std::chrono::steady_clock::now() < queue_.front().due) {
        cv_.wait_until(lock, queue_.front().due);
        continue;
      }
      Item item = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      handler_(item.sample, item.info);
      lock.lock();
    }
  }

  std::shared_ptr<const TopicFaults> faults_;
  Handler handler_;
  // Atomic: a vendor may call a reader's listener from more than one receive thread.
  std::atomic<uint64_t> corrupted_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  std::chrono::steady_clock::time_point last_due_{};
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace detail
}  // namespace tandem::bus
