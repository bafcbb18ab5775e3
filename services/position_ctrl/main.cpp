// tandem-position-ctrl: reference + state -> attitude setpoint (U_th, Phi_c and derivatives).
// If the reference goes stale (admittance lost) it goes on from the last reference with the
// admittance's model and the person's wrench (it follows the person, tandem/human_wrench) and
// blends the returning admittance's back in (docs/failsafe.md);
// it publishes its own state (K_v hat, command filter and its compensation) on a TRANSIENT_LOCAL topic and resumes
// from it after a restart. Wiring only; the controller is chain::PositionStage.
#include <mutex>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/chain/lost_uav.hpp"
#include "tandem/chain/standby_sync.hpp"
#include "tandem/runtime/hot_path.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/standby.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
struct Position {
  explicit Position(runtime::ServiceContext& ctx)
      : ctx(ctx), lockstep(ctx.mode() == runtime::Mode::lockstep),
        // Tolerance 1 in both modes: during the failsafe a step is decided without waiting, so
        // the returning input of that step arrives just after it (as for the agents).
        stage(ctx.params()), reference_fs(ctx.params(), !lockstep), lost_uav(ctx.params()),
        out(ctx.publisher<msg::AttitudeSetpoint>(topics::setpoint, 2)),
        state_out(ctx.publisher<msg::PositionCtrlState>(topics::position_ctrl_state, 0)),
        deadline(chain::lockstep_wait_ms(ctx.deployment().lockstep_input_timeout_ms, chain::LockstepWaiter::position_ctrl)) {}

  void on_reference(const msg::Reference& r) {
    std::lock_guard lock(mutex);
    if (!references.put(r)) return ctx.reject(topics::reference, "stale or repeated step " + std::to_string(r.header.step));
    reference_fs.saw_reference(r.header.step);
    latest_reference = r;
    if (lockstep) try_step(false);
  }
  void on_wrench(const msg::HumanWrench& w) {
    std::lock_guard lock(mutex);
    // Realtime takes the newest; lockstep the step's own.
    if (lockstep && !wrenches.put(w)) return ctx.reject(topics::human_wrench, "stale or repeated step " + std::to_string(w.header.step));
    reference_fs.saw_wrench(w.header.step);
    if (!newest_wrench || w.header.step > newest_wrench->header.step) newest_wrench = w;
    if (lockstep) try_step(false);
  }
  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (latest_state && s.header.step <= latest_state->header.step) return ctx.reject(topics::state, "out of order");
    if (!latest_state && restored_kv) {
      // Resuming after a restart: K_v hat continues from the predecessor; the command filter
      // starts at the measured attitude (the predecessor's filter state is as old as the gap).
      control::PositionControllerState c;
      c.kv_hat = *restored_kv;
      control::CommandFilterState f;
      f.value = chain::to_vec3(s.attitude_rad);
      f.rate = chain::to_vec3(s.euler_rate_radps);
      stage.restore(c, f);
    }
    latest_state = s;
    deadline.start();
    try_step(false);
  }
  /// The service's main thread: decides a pending lockstep step without its input once the
  /// input timeout has passed.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    deadline.run(
        lock, [this] { return ctx.stop_requested(); },
        [this] { return lockstep && latest_state && latest_state->header.step > done_step && reference_fs.established(); },
        [this] { try_step(true); });
  }

  // Lockstep: step k from reference k and state k (waiting for the reference while it is live,
  // and for wrench k while the reference is lost and the wrench live). Realtime: on every
  // state, with the newest reference and wrench.
  void try_step(bool timed_out) {
    if (!latest_state || latest_state->header.step <= done_step) return;
    const long long k = latest_state->header.step;
    const bool have = lockstep && references.complete(k);
    const bool have_wrench = lockstep && wrenches.complete(k);
    if (lockstep && !have && reference_fs.live() && !timed_out) return;
    // The wrench is followed only while the reference is lost: only then is it waited for.
    if (lockstep && !have_wrench && !reference_fs.live() && reference_fs.wrench_live() && reference_fs.wrench_established() &&
        !timed_out) {
      return;
    }
    std::optional<msg::Reference> of_step;
    if (have) of_step = references.take(k).front();
    references.drop_before(k);
    std::optional<msg::HumanWrench> wrench = lockstep ? std::nullopt : newest_wrench;
    if (have_wrench) wrench = wrenches.take(k).front();
    wrenches.drop_before(k + 1);
    const auto selected = reference_fs.select(k, of_step ? &*of_step : nullptr, latest_reference ? &*latest_reference : nullptr,
                                              wrench ? &*wrench : nullptr);
    for (const chain::Transition& t : reference_fs.transitions().take()) ctx.report_transition(t);
    if (!selected) return;   // nothing to track yet
    // A lost agent: the reference comes to rest, descends and lands (chain::LostUavLanding).
    const msg::Reference r = lost_uav.step(*selected, *latest_state);
    for (const chain::Transition& t : lost_uav.transitions().take()) ctx.report_transition(t);
    // Hot standby: a backup continues from the primary's state after the previous step, and in
    // lockstep publishes only the steps whose state is the primary's (chain::StandbySync).
    bool in_step = true;
    if (ctx.backup()) {
      const auto primary = primary_state.of_step(k - 1);
      if (primary) stage.restore(*primary);
      const bool was_in_step = sync.in_step();
      if (lockstep && !sync.before_step(k, primary.has_value())) {
        in_step = false;
        if (was_in_step || sync.withheld() == 1) ctx.log().warn("step {}: out of step with the primary, outputs withheld until its state comes", k);
        ctx.set_detail("standby: steps withheld " + std::to_string(sync.withheld()));
      }
    }
    msg::AttitudeSetpoint sp = stage.step(r, *latest_state);
    if (in_step) {
      out.publish(sp);
      msg::PositionCtrlState st = stage.published_state(k);
      state_out.publish(st);
      standby.published([this, sp]() mutable { out.publish(sp); });
    }
    done_step = k;
  }

  /// Restart with state: resume K_v hat from the last state a previous instance published.
  void restore(const msg::PositionCtrlState& st) {
    std::lock_guard lock(mutex);
    restored_kv = chain::to_vec3(st.kv_hat);
    ctx.log().warn("resuming from the published state of step {}: kv_hat [{}, {}, {}]", st.header.step,
                   st.kv_hat[0], st.kv_hat[1], st.kv_hat[2]);
  }

  runtime::ServiceContext& ctx;
  const bool lockstep;
  std::mutex mutex;
  chain::PositionStage stage;
  chain::ReferenceFailsafe reference_fs;   // coast while the admittance is lost, blend it back
  chain::LostUavLanding lost_uav;          // a lost agent: come to rest, descend, land
  runtime::StepInbox<msg::Reference> references;
  runtime::StepInbox<msg::HumanWrench> wrenches;
  std::optional<msg::HumanWrench> newest_wrench;   // realtime
  std::optional<msg::Reference> latest_reference;
  std::optional<msg::PlantState> latest_state;
  runtime::Publisher<msg::AttitudeSetpoint> out;
  runtime::Publisher<msg::PositionCtrlState> state_out;
  runtime::StepDeadline deadline;
  long long done_step = -1;
  std::optional<control::Vec3> restored_kv;
  runtime::RecentSamples<msg::PositionCtrlState> primary_state;   // a backup follows it
  chain::StandbySync sync;                                         // and publishes only in step
  runtime::StandbyRepublisher standby{ctx, mutex};                  // last: stops first
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("position-ctrl", "tandem-position-ctrl: adaptive backstepping position controller");
  svc.enable_standby();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto p = std::make_shared<Position>(ctx);
    // Read the previous instance's state (if any) before taking part in the chain.
    if (auto previous = runtime::read_last<msg::PositionCtrlState>(ctx, topics::position_ctrl_state)) p->restore(*previous);
    ctx.subscribe<msg::Reference>(topics::reference, 1, [p](const msg::Reference& r, const bus::SampleInfo&) { p->on_reference(r); });
    ctx.subscribe<msg::PlantState>(topics::state, 1, [p](const msg::PlantState& s, const bus::SampleInfo&) { p->on_state(s); });
    ctx.subscribe<msg::HumanWrench>(topics::human_wrench, 1, [p](const msg::HumanWrench& w, const bus::SampleInfo&) { p->on_wrench(w); });
    if (ctx.backup()) {
      ctx.subscribe<msg::PositionCtrlState>(topics::position_ctrl_state, 0,
                                            [p](const msg::PositionCtrlState& st, const bus::SampleInfo&) { p->primary_state.put(st); });
    }
    if (!ctx.wait_ready()) return;
    p->run_until_stopped();
  });
}
