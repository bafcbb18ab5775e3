// tandem-actuator-agent --uav K: this quadrotor's slice of u_d* -> its four rotor speeds.
// Failsafes (docs/failsafe.md): a stale allocation (position controller, attitude controller or
// allocator lost) or a tripped loss-of-control watchdog -> the local emergency controller, handed
// back, blended, after enough fresh allocations (never after a loss of control); realtime only, a
// lost plant state -> hold the last command, then ramp the thrust down. Wiring only:
// chain::AgentStage, chain::EmergencyController, control::LossOfControlWatchdog,
// runtime::InputLiveness.
#include <mutex>

#include "tandem/chain/emergency.hpp"
#include "tandem/chain/stages.hpp"
#include "tandem/control/watchdog.hpp"
#include "tandem/runtime/liveness.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using chain::RotorMode;
using runtime::topics::allocation;
using runtime::topics::rotor_cmd;
using runtime::topics::state;
using Clock = std::chrono::steady_clock;

namespace {
enum class Mode { normal, emergency, handback, state_lost };
const char* name(Mode m) {
  switch (m) {
    case Mode::normal: return "normal";
    case Mode::emergency: return "emergency";
    case Mode::handback: return "handback";
    case Mode::state_lost: return "state-lost";
  }
  return "?";
}

struct Agent {
  Agent(runtime::ServiceContext& ctx, int uav)
      : ctx(ctx), fs(ctx.params().control.failsafe), lockstep(ctx.mode() == runtime::Mode::lockstep),
        stage(ctx.params(), uav), local(ctx.params(), uav), watchdog(fs),
        // Tolerance 1 in both modes: while the local controller flies, the chain's allocation of
        // a step arrives only after this agent has already answered that step.
        alloc_live(ctx.params().control.stale_after_periods(!lockstep), fs.handback_fresh_inputs, 1),
        out(ctx.publisher<msg::RotorCmd>(rotor_cmd, 1)), deadline(fs.lockstep_input_timeout_ms),
        state_stale(std::chrono::duration<double>(ctx.params().control.stale_after_periods(true) * ctx.params().control.dt_s())) {}

  void on_allocation(const msg::Allocation& a) {
    // The allocation topic carries every UAV's instance; this agent takes only its own.
    if (a.uav_id != stage.uav_id()) return;
    std::lock_guard lock(mutex);
    if (!allocations.put(a)) return ctx.reject(allocation, "stale or repeated step " + std::to_string(a.header.step));
    alloc_live.saw(a.header.step);
    if (lockstep) return try_lockstep_step(false);
    // Realtime: the newest allocation is applied as it arrives, also when it is a few periods
    // late (a delayed link): until it is stale that is still the chain's best command.
    const auto taken = allocations.take(a.header.step);
    if (latest_state && (mode == Mode::normal || mode == Mode::handback)) command(taken.front(), a.header.step);
  }

  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (latest_state && s.header.step <= latest_state->header.step) return ctx.reject(state, "out of order");
    latest_state = s;
    last_state_at = Clock::now();
    if (mode == Mode::state_lost) transition(s.header.step, before_state_loss, "the plant state returned");
    if (lockstep) {
      deadline.start();
      return try_lockstep_step(false);
    }
    decide(s.header.step);
    if (mode == Mode::emergency) publish_local(s);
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

  /// The service's main thread. Lockstep: decides a pending step without its input once the
  /// input timeout has passed. Realtime: watches the plant state's age every period.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    if (lockstep) {
      deadline.run(
          lock, [this] { return ctx.stop_requested(); },
          [this] { return latest_state && latest_state->header.step > done_step && alloc_live.established(); },
          [this] { try_lockstep_step(true); });
      return;
    }
    const auto period = std::chrono::duration<double>(ctx.params().control.dt_s());
    for (;;) {
      lock.unlock();
      if (ctx.wait_for_stop(std::chrono::duration_cast<std::chrono::nanoseconds>(period))) return;
      lock.lock();
      if (!latest_state || !last_cmd) continue;
      const auto since = Clock::now() - last_state_at;
      if (mode != Mode::state_lost && since > state_stale) {
        before_state_loss = mode == Mode::handback ? Mode::normal : mode;
        transition(latest_state->header.step, Mode::state_lost, "no plant state for " +
                   std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(since).count()) + " ms");
        state_lost_cmd = *last_cmd;
      }
      if (mode == Mode::state_lost) publish_state_loss(std::chrono::duration<double>(since - state_stale).count());
    }
  }

  void decide(long long k) {
    if (mode != Mode::emergency) {
      if (const auto why = watchdog.check(chain::to_vec3(latest_state->attitude_rad), chain::to_vec3(latest_state->body_rate_radps))) {
        lost_control = true;   // latched: the chain cannot fly this vehicle, land instead
        local.engage(*latest_state);
        return transition(k, Mode::emergency, *why);
      }
    }
    const auto t = alloc_live.evaluate(k);
    if (!t) return;
    if (!t->now_live && mode != Mode::emergency) {
      local.engage(*latest_state);
      transition(k, Mode::emergency, t->reason);
    } else if (t->now_live && mode == Mode::emergency && !lost_control) {
      blend_step = 0;
      transition(k, Mode::handback, t->reason);
    }
  }

  void transition(long long k, Mode to, const std::string& reason) {
    if (to == mode) return;
    ctx.report_transition(k, to == Mode::state_lost || mode == Mode::state_lost ? state : allocation, name(mode), name(to), reason);
    mode = to;
  }

  void command(const msg::Allocation& a, long long k) {
    msg::Allocation applied = a;
    if (mode == Mode::handback) {
      // Bumpless: blend from the local controller's command to the chain's.
      const double alpha = static_cast<double>(++blend_step) / fs.handback_blend_steps;
      applied = chain::blend(local.step(*latest_state), a, alpha);
      if (blend_step >= fs.handback_blend_steps) {
        transition(k, Mode::normal, "blend complete");
        local.disengage();
      }
    }
    publish(stage.step(applied), k, mode == Mode::handback ? RotorMode::handback : RotorMode::normal);
  }
  void publish_local(const msg::PlantState& s) {
    allocations.drop_before(s.header.step);   // seen for freshness only
    publish(stage.step(local.step(s)), s.header.step, RotorMode::emergency);
  }
  void hold(long long k) {
    msg::RotorCmd c = last_cmd.value_or(stage.step(msg::Allocation{}));
    publish(c, k, static_cast<RotorMode>(c.mode));
  }
  // Plant state lost: the last command, held, then its thrust ramped down to zero.
  void publish_state_loss(double since_loss_s) {
    const double scale = control::state_loss_speed_scale(fs, since_loss_s);
    msg::RotorCmd c = state_lost_cmd;
    for (double& w : c.rotor_speed_radps) w *= scale;
    if (scale == 0.0 && !rotors_stopped) {
      rotors_stopped = true;
      ctx.log().warn("plant state lost for {:.1f} s: rotors stopped", since_loss_s + fs.state_loss_hold_s);
    }
    publish(c, c.header.step, scale == 1.0 ? RotorMode::hold : RotorMode::ramp_down);
  }
  void publish(msg::RotorCmd c, long long k, RotorMode m) {
    c.header.step = k;
    c.mode = static_cast<std::uint8_t>(m);
    if (mode != Mode::state_lost) last_cmd = c;
    out.publish(c);
  }

  runtime::ServiceContext& ctx;
  const control::FailsafeParams fs;
  const bool lockstep;
  std::mutex mutex;
  chain::AgentStage stage;
  chain::EmergencyController local;
  control::LossOfControlWatchdog watchdog;
  runtime::InputLiveness alloc_live;
  runtime::StepInbox<msg::Allocation> allocations;
  runtime::Publisher<msg::RotorCmd> out;
  std::optional<msg::PlantState> latest_state;
  std::optional<msg::RotorCmd> last_cmd;
  runtime::StepDeadline deadline;
  const std::chrono::duration<double> state_stale;
  Clock::time_point last_state_at{};
  msg::RotorCmd state_lost_cmd{};
  long long done_step = -1;
  Mode mode = Mode::normal, before_state_loss = Mode::normal;
  int blend_step = 0;
  bool lost_control = false, rotors_stopped = false;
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
