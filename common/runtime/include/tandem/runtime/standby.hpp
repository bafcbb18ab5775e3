// Hot standby helpers (docs/failsafe.md, "Hot standby").
//
// A backup runs the same stage on the same inputs as its primary and publishes the same
// topics with a lower EXCLUSIVE ownership strength: every consumer's reader drops the backup's
// samples while the primary is alive. When the primary dies, a reader switches to the backup
// once the primary's liveliness lease has run out, and takes the backup's *next* sample; the
// copy of the step the consumer is waiting for was dropped before. In lockstep nothing new
// comes until that step is done, so a backup repeats its newest step's outputs while the chain
// stands still (StandbyRepublisher); the consumers get each step once (ServiceContext drops
// repeats on the standby topics). In realtime the next period's sample comes anyway.
//
// Experimental, off by default (control.standby.takeover_after_ms = 0; docs/failsafe.md).
// A Fast DDS 2.9 reader does not give up an owner whose lease expired: it keeps a killed
// primary until the primary's participant lease runs out (10-20 s). So once the chain has
// stood still for control.standby.takeover_after_ms (past its first steps) while its primary
// has not delivered the newest step (ServiceContext::standby_primary_behind), the backup takes
// over for good: it raises its writers' strength above every primary's
// (ServiceContext::take_over_standby), which readers of both vendors follow at once. A takeover while the primary is merely slow
// (a loaded machine) costs nothing in lockstep, where both publish the same samples.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/runtime/service.hpp"

namespace tandem::runtime {

class StandbyRepublisher {
 public:
  /// Active for a backup in lockstep; otherwise published() only drops the callback. `mutex`
  /// is the service's: published() is called with it held, and the repeats run under it.
  StandbyRepublisher(ServiceContext& ctx, std::mutex& mutex)
      : ctx_(ctx),
        mutex_(mutex),
        active_(ctx.backup() && ctx.mode() == Mode::lockstep && standby_ownership()),
        period_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double, std::milli>(ctx.deployment().standby.republish_ms))),
        // Beyond the last consumer's wait every consumer has decided the step without it.
        give_up_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(
            chain::lockstep_wait_ms(ctx.deployment().lockstep_input_timeout_ms, chain::LockstepWaiter::plant)))),
        take_over_after_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double, std::milli>(ctx.deployment().standby.takeover_after_ms))) {
    if (active_) thread_ = std::thread([this] { loop(); });
  }
  ~StandbyRepublisher() {
    if (thread_.joinable()) thread_.join();   // the loop ends with the service's stop
  }
  StandbyRepublisher(const StandbyRepublisher&) = delete;
  StandbyRepublisher& operator=(const StandbyRepublisher&) = delete;

  /// A step's outputs were just published (service mutex held); `again` publishes them again.
  void published(std::function<void()> again) {
    if (!active_) return;
    again_ = std::move(again);
    since_ = last_ = Clock::now();
    ++steps_;
  }
  /// How many repeats were published (service mutex held).
  unsigned long long repeats() const { return repeats_; }

 private:
  using Clock = std::chrono::steady_clock;
  void loop() {
    while (!ctx_.wait_for_stop(period_ / 2)) {
      bool due = false;
      Clock::duration still{};
      {
        std::lock_guard lock(mutex_);
        const auto now = Clock::now();
        if (!again_ || now - last_ < period_ || now - since_ > give_up_) continue;
        still = now - since_;
        // Not in the first steps, which are slow everywhere (a stand-still there is no fault).
        due = take_over_after_ > Clock::duration::zero() && !took_over_ && steps_ > kWarmUpSteps &&
              still >= take_over_after_;
      }
      // Only while the primary has not delivered the step the chain waits on (a chain that
      // stands still elsewhere leaves it in charge). Without the service's mutex: changing a
      // writer's QoS goes through the middleware's discovery, whose threads may be waiting for
      // that mutex in the service's input callback (a Fast DDS backup hung there).
      if (due && ctx_.standby_primary_behind()) {
        took_over_ = true;   // once: a refusal is not retried every period
        take_over(still);
      }
      std::lock_guard lock(mutex_);
      // Again: a new step may have been published while the mutex was free.
      if (!again_ || Clock::now() - last_ < period_) continue;
      again_();
      last_ = Clock::now();
      if (repeats_++ % 100 == 0) ctx_.log().debug("chain standing still: repeated the newest step ({} repeats)", repeats_);
    }
  }

  void take_over(Clock::duration still) {
    const double still_ms = std::chrono::duration<double, std::milli>(still).count();
    try {
      if (ctx_.take_over_standby()) {
        ctx_.log().warn("took over: the chain stood still for {:.0f} ms; the standby topics' writers now have "
                        "ownership strength {}", still_ms, ctx_.ownership_strength());
      }
    } catch (const std::exception& e) {
      ctx_.log().error("could not take over after the chain stood still for {:.0f} ms: {}", still_ms, e.what());
    }
  }

  ServiceContext& ctx_;
  std::mutex& mutex_;
  const bool active_;
  const Clock::duration period_, give_up_, take_over_after_;
  bool took_over_ = false;
  static constexpr unsigned long long kWarmUpSteps = 100;
  unsigned long long steps_ = 0;   // steps published
  std::function<void()> again_;
  Clock::time_point since_{}, last_{};
  unsigned long long repeats_ = 0;
  std::thread thread_;
};

/// The recent samples of a topic by step, handed from a middleware callback to the service
/// under their own lock: a callback that may run inside the service's own write (Cyclone
/// delivers to readers in the same process synchronously) must not take the service's mutex.
template <class T>
class RecentSamples {
 public:
  explicit RecentSamples(std::size_t keep = 64) : keep_(keep) {}
  void put(const T& sample) {
    std::lock_guard lock(mutex_);
    by_step_[sample.header.step] = sample;
    while (by_step_.size() > keep_) by_step_.erase(by_step_.begin());
  }
  /// The sample of `step`, if it arrived and is still kept.
  std::optional<T> of_step(long long step) const {
    std::lock_guard lock(mutex_);
    if (auto it = by_step_.find(step); it != by_step_.end()) return it->second;
    return std::nullopt;
  }

 private:
  std::size_t keep_;
  mutable std::mutex mutex_;
  std::map<long long, T> by_step_;
};

}  // namespace tandem::runtime
