// tandem-actuator-agent --uav K: this quadrotor's slice of u_d* (its own topic,
// tandem/allocation/uavK) -> its four rotor speeds.
// Failsafes (docs/failsafe.md): a stale allocation (position controller, attitude controller or
// allocator lost) or a tripped loss-of-control watchdog -> the local emergency controller (it
// follows the person's wrench, tandem/human_wrench), handed
// back, blended, after enough fresh allocations (never after a loss of control); realtime only, a
// lost plant state -> hold the last command, then ramp the thrust down. Wiring only: the rules
// are chain::AgentFailsafe; this file times the lockstep wait and the realtime state loss.
#include <atomic>
#include <mutex>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/state_watch.hpp"
#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using runtime::topics::allocation_slice;
using runtime::topics::human_wrench;
using runtime::topics::rotor_cmd;
using runtime::topics::state;
using Clock = std::chrono::steady_clock;

namespace {
struct Agent {
  Agent(runtime::ServiceContext& ctx, int uav)
      : ctx(ctx), lockstep(ctx.mode() == runtime::Mode::lockstep), failsafe(ctx.params(), uav, !lockstep),
        out(ctx.publisher<msg::RotorCmd>(rotor_cmd, 1)), deadline(chain::lockstep_wait_ms(ctx.deployment().lockstep_input_timeout_ms, chain::LockstepWaiter::agent)),
        state_stale(std::chrono::duration<double>(ctx.params().control.stale_after_periods(true) * ctx.params().control.dt_s())),
        state_watch(std::chrono::duration_cast<Clock::duration>(state_stale)) {}

  void on_allocation(const msg::Allocation& a) {
    // This agent reads only its own UAV's slice: another UAV's sample there is a fault.
    if (a.uav_id != failsafe.uav_id()) {
      other_uav_allocations.fetch_add(1, std::memory_order_relaxed);
      return ctx.reject(allocation_slice(failsafe.uav_id()), "UAV " + std::to_string(a.uav_id) + "'s allocation");
    }
    own_allocations.fetch_add(1, std::memory_order_relaxed);
    std::lock_guard lock(mutex);
    if (!allocations.put(a)) return ctx.reject(allocation_slice(failsafe.uav_id()), "stale or repeated step " + std::to_string(a.header.step));
    failsafe.saw_allocation(a.header.step);
    if (lockstep) return try_lockstep_step(false);
    // Realtime: the newest allocation is applied as it arrives, also when it is a few periods
    // late (a delayed link): until it is stale that is still the chain's best command.
    const auto taken = allocations.take(a.header.step);
    const auto m = failsafe.mode();
    if (have_state && (m == chain::AgentMode::normal || m == chain::AgentMode::handback)) publish(failsafe.command(taken.front(), a.header.step));
  }

  // The person's wrench: the local controller follows it (lockstep: the step's own).
  void on_wrench(const msg::HumanWrench& w) {
    std::lock_guard lock(mutex);
    // Realtime takes the newest; lockstep the step's own.
    if (lockstep && !wrenches.put(w)) return ctx.reject(human_wrench, "stale or repeated step " + std::to_string(w.header.step));
    failsafe.saw_wrench(w.header.step);
    if (!newest_wrench || w.header.step > newest_wrench->header.step) newest_wrench = w;
    if (lockstep) try_lockstep_step(false);
  }

  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (have_state && s.header.step <= state_step) return ctx.reject(state, "out of order");
    have_state = true;
    state_step = s.header.step;
    latest_state = s;
    state_watch.saw(Clock::now());
    failsafe.state_returned(s.header.step);
    if (lockstep) {
      deadline.start();
      return try_lockstep_step(false);
    }
    if (const auto local = failsafe.decide(s, newest_wrench ? &*newest_wrench : nullptr)) publish(*local);
    report();
  }

  // Lockstep: step k is decided once its allocation is in (and, while the local controller
  // flies or the allocation is lost, the person's wrench of the step), or, if one is lost or
  // late beyond the timeout, without it.
  void try_lockstep_step(bool timed_out) {
    if (!have_state || state_step <= done_step) return;
    const long long k = state_step;
    const bool have = allocations.complete(k);
    const bool have_wrench = wrenches.complete(k);
    if (!have && failsafe.allocation_live() && !timed_out) return;   // wait for it
    // The wrench is followed only by the local controller (engaged, or about to be: the
    // allocation lost): only then is it waited for.
    const bool local = failsafe.mode() == chain::AgentMode::emergency || failsafe.mode() == chain::AgentMode::ready;
    if (!have_wrench && (local || !failsafe.allocation_live()) && failsafe.wrench_live() && failsafe.wrench_established() &&
        !timed_out) {
      return;
    }
    std::optional<msg::HumanWrench> wrench;
    if (have_wrench) wrench = wrenches.take(k).front();
    wrenches.drop_before(k + 1);
    if (const auto local = failsafe.decide(latest_state, wrench ? &*wrench : nullptr)) {
      allocations.drop_before(k);   // seen for freshness only
      publish(*local);
    } else {
      publish(have ? failsafe.command(allocations.take(k).front(), k) : failsafe.hold(k));
    }
    report();
    done_step = k;
  }

  /// The service's main thread. Lockstep: decides a pending step without its input once the
  /// input timeout has passed. Realtime: watches the plant state's age every period.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    if (lockstep) {
      deadline.run(
          lock, [this] { return ctx.stop_requested(); },
          [this] { return have_state && state_step > done_step && failsafe.allocation_established(); },
          [this] { try_lockstep_step(true); });
      return;
    }
    const auto period = std::chrono::duration<double>(ctx.params().control.dt_s());
    for (;;) {
      lock.unlock();
      if (ctx.wait_for_stop(std::chrono::duration_cast<std::chrono::nanoseconds>(period))) return;
      lock.lock();
      if (!have_state || !failsafe.last_command()) continue;
      const auto now = Clock::now();
      const bool lost = state_watch.lost(now);
      const auto since = state_watch.since(now);
      if (failsafe.mode() != chain::AgentMode::state_lost && lost) {
        failsafe.state_lost(state_step, "no plant state for " +
                            std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(since).count()) + " ms");
      }
      if (failsafe.mode() == chain::AgentMode::state_lost) {
        const bool stopped_before = failsafe.rotors_stopped();
        publish(failsafe.state_loss_command(std::chrono::duration<double>(since - state_stale).count()));
        if (failsafe.rotors_stopped() && !stopped_before) {
          ctx.log().warn("plant state lost for {:.1f} s: rotors stopped",
                         std::chrono::duration<double>(since - state_stale).count() + ctx.params().control.failsafe.state_loss_hold_s);
        }
      }
      report();
    }
  }

  /// How many allocation samples reached this agent: its own UAV's and the other UAVs' (none:
  /// it reads only its own slice).
  void log_allocations_received() {
    ctx.log().info("allocations received: {} of UAV {}, {} of other UAVs", own_allocations.load(), failsafe.uav_id(),
                   other_uav_allocations.load());
  }

  void report() {
    for (const chain::Transition& t : failsafe.transitions().take()) ctx.report_transition(t);
  }
  void publish(msg::RotorCmd c) { out.publish(c); }

  runtime::ServiceContext& ctx;
  const bool lockstep;
  std::mutex mutex;
  chain::AgentFailsafe failsafe;
  runtime::StepInbox<msg::Allocation> allocations;
  runtime::StepInbox<msg::HumanWrench> wrenches;
  std::optional<msg::HumanWrench> newest_wrench;   // realtime
  runtime::Publisher<msg::RotorCmd> out;
  msg::PlantState latest_state{};
  bool have_state = false;
  long long state_step = -1;
  runtime::StepDeadline deadline;
  const std::chrono::duration<double> state_stale;
  chain::StateWatch state_watch;   // realtime
  long long done_step = -1;
  std::atomic<uint64_t> own_allocations{0}, other_uav_allocations{0};
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("agent", "tandem-actuator-agent: one quadrotor's mixer, from its slice of the allocation");
  int uav = 0;
  svc.cli()
      .add_option("--uav", uav, "this agent's UAV id (1..N)")
      ->required()
      ->each([&svc](const std::string& id) { svc.default_name("agent-" + id); });
  return svc.run(argc, argv, [&uav](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Agent>(ctx, uav);
    ctx.subscribe<msg::Allocation>(allocation_slice(uav), 1, [a](const msg::Allocation& al, const bus::SampleInfo&) { a->on_allocation(al); });
    ctx.subscribe<msg::PlantState>(state, 1, [a](const msg::PlantState& s, const bus::SampleInfo&) { a->on_state(s); });
    ctx.subscribe<msg::HumanWrench>(human_wrench, 1, [a](const msg::HumanWrench& w, const bus::SampleInfo&) { a->on_wrench(w); });
    if (ctx.wait_ready()) a->run_until_stopped();
    a->log_allocations_received();
  });
}
