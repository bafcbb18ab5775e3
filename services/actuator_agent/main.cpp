// tandem-actuator-agent --uav K: this quadrotor's slice of u_d* -> its four rotor speeds.
// When the allocation goes stale (position controller, attitude controller or allocator lost)
// it flies on its local emergency controller and hands back, blended, after enough fresh
// allocations (docs/failsafe.md). Wiring only: chain::AgentStage, chain::EmergencyController,
// runtime::InputLiveness.
#include <mutex>

#include "tandem/chain/emergency.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/runtime/liveness.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using runtime::topics::allocation;
using runtime::topics::rotor_cmd;
using runtime::topics::state;

namespace {
enum class Mode { normal, emergency, handback };
const char* name(Mode m) { return m == Mode::normal ? "normal" : m == Mode::emergency ? "emergency" : "handback"; }

struct Agent {
  Agent(runtime::ServiceContext& ctx, int uav)
      : ctx(ctx), fs(ctx.params().control.failsafe), lockstep(ctx.mode() == runtime::Mode::lockstep),
        stage(ctx.params(), uav), local(ctx.params(), uav),
        // Tolerance 1 in both modes: while the local controller flies, the chain's allocation of
        // a step arrives only after this agent has already answered that step.
        alloc_live(ctx.params().control.stale_after_periods(!lockstep), fs.handback_fresh_inputs, 1),
        out(ctx.publisher<msg::RotorCmd>(rotor_cmd, 1)),
        deadline(fs.lockstep_input_timeout_ms) {}

  void on_allocation(const msg::Allocation& a) {
    // The allocation topic carries every UAV's instance; this agent takes only its own.
    if (a.uav_id != stage.uav_id()) return;
    std::lock_guard lock(mutex);
    if (!allocations.put(a)) return ctx.reject(allocation, "stale or repeated step " + std::to_string(a.header.step));
    alloc_live.saw(a.header.step);
    if (lockstep) {
      try_lockstep_step(false);
    } else if (mode != Mode::emergency && latest_state && a.header.step >= latest_state->header.step - 1) {
      // Realtime, chain alive: the allocation of the newest state is applied as it arrives.
      const auto taken = allocations.take(a.header.step);
      command(taken.front(), a.header.step);
    }
  }

  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (latest_state && s.header.step <= latest_state->header.step) return ctx.reject(state, "out of order");
    latest_state = s;
    if (lockstep) {
      deadline.start();
      try_lockstep_step(false);
    } else {
      decide(s.header.step);
      if (mode == Mode::emergency) publish_local(s);
    }
  }

  // Lockstep: step k is decided once its allocation is in, or, if the allocation is lost or
  // late beyond the timeout, without it.
  void try_lockstep_step(bool timed_out) {
    if (!latest_state || latest_state->header.step <= done_step) return;
    const long long k = latest_state->header.step;
    const bool have = allocations.complete(k);
    if (!have && alloc_live.live() && !timed_out) return;   // wait for it
    decide(k);
    if (mode == Mode::emergency) {
      publish_local(*latest_state);
    } else if (have) {
      command(allocations.take(k).front(), k);
    } else {
      hold(k);   // missing for fewer than the stale periods: hold the last command
    }
    done_step = k;
  }

  /// The service's main thread: decides a pending lockstep step without its input once the
  /// input timeout has passed.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    deadline.run(
        lock, [this] { return ctx.stop_requested(); },
        [this] { return lockstep && latest_state && latest_state->header.step > done_step && alloc_live.established(); },
        [this] { try_lockstep_step(true); });
  }

  void decide(long long k) {
    const auto t = alloc_live.evaluate(k);
    if (!t) return;
    const Mode from = mode;
    if (!t->now_live) {
      mode = Mode::emergency;
      local.engage(*latest_state);
    } else if (mode == Mode::emergency) {
      mode = Mode::handback;
      blend_step = 0;
    }
    if (from != mode) ctx.report_transition(k, allocation, name(from), name(mode), t->reason);
  }

  void command(const msg::Allocation& a, long long k) {
    msg::Allocation applied = a;
    if (mode == Mode::handback) {
      // Bumpless: blend from the local controller's command to the chain's.
      const double alpha = static_cast<double>(++blend_step) / fs.handback_blend_steps;
      applied = chain::blend(local.step(*latest_state), a, alpha);
      if (blend_step >= fs.handback_blend_steps) {
        ctx.report_transition(k, allocation, name(mode), name(Mode::normal), "blend complete");
        mode = Mode::normal;
        local.disengage();
      }
    }
    publish(stage.step(applied), k);
  }
  void publish_local(const msg::PlantState& s) {
    allocations.drop_before(s.header.step);   // seen for freshness only
    publish(stage.step(local.step(s)), s.header.step);
  }
  void hold(long long k) {
    msg::RotorCmd c = last_cmd.value_or(stage.step(msg::Allocation{}));
    publish(c, k);
  }
  void publish(msg::RotorCmd c, long long k) {
    c.header.step = k;
    c.mode = static_cast<std::uint8_t>(mode == Mode::normal ? chain::RotorMode::normal : chain::RotorMode::emergency);
    last_cmd = c;
    out.publish(c);
  }

  runtime::ServiceContext& ctx;
  const control::FailsafeParams fs;
  const bool lockstep;
  std::mutex mutex;
  chain::AgentStage stage;
  chain::EmergencyController local;
  runtime::InputLiveness alloc_live;
  runtime::StepInbox<msg::Allocation> allocations;
  runtime::Publisher<msg::RotorCmd> out;
  std::optional<msg::PlantState> latest_state;
  std::optional<msg::RotorCmd> last_cmd;
  runtime::StepDeadline deadline;
  long long done_step = -1;
  Mode mode = Mode::normal;
  int blend_step = 0;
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
    ctx.subscribe<msg::Allocation>(allocation, 1, [a](const msg::Allocation& al, const bus::SampleInfo&) { a->on_allocation(al); });
    ctx.subscribe<msg::PlantState>(state, 1, [a](const msg::PlantState& s, const bus::SampleInfo&) { a->on_state(s); });
    if (!ctx.wait_ready()) return;
    a->run_until_stopped();
  });
}
