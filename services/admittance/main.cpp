// tandem-admittance: the estimated human wrench -> the admittance reference, with the
// mission's take-off and landing. The plant state is its clock: if the force bridge is lost it
// carries on with zero force (holding where the admittance comes to rest); while the agents fly
// on their local controllers it follows the measured motion, so that hand-back is bumpless; it
// publishes its own state (TRANSIENT_LOCAL) and a restarted instance resumes from it
// (docs/failsafe.md). Wiring only: chain::AdmittanceStage, runtime::InputLiveness.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/liveness.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
constexpr long long kMaxCatchUpSteps = 100;   // longer gaps are a loss, handled as such

struct Admittance {
  explicit Admittance(runtime::ServiceContext& ctx)
      : ctx(ctx), fs(ctx.params().control.failsafe), lockstep(ctx.mode() == runtime::Mode::lockstep),
        stage(ctx.params(), ctx.scenario()),
        // Tolerance 1 in both modes: during the failsafe a step is decided without waiting, so
        // the returning input of that step arrives just after it (as for the agents).
        wrench_live(ctx.params().control.stale_after_periods(!lockstep), fs.handback_fresh_inputs, 1),
        out(ctx.publisher<msg::Reference>(topics::reference, 2)),
        state_out(ctx.publisher<msg::AdmittanceState>(topics::admittance_state, 0)),
        deadline(fs.lockstep_input_timeout_ms) {}

  void on_wrench(const msg::HumanWrench& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= done_step && !lockstep) {
      return ctx.reject(topics::human_wrench, "out of order: step " + std::to_string(w.header.step) + " after " + std::to_string(done_step));
    }
    if (lockstep && !wrenches.put(w)) return ctx.reject(topics::human_wrench, "stale or repeated step " + std::to_string(w.header.step));
    wrench_live.saw(w.header.step);
    if (lockstep) return try_step(false);
    if (latest_state) produce(w, *latest_state);   // realtime: as the force arrives
  }

  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (latest_state && s.header.step <= latest_state->header.step) return ctx.reject(topics::state, "out of order");
    latest_state = s;
    if (lockstep) {
      deadline.start();
      return try_step(false);
    }
    evaluate(s.header.step);
    if (!wrench_live.live()) produce(zero_force(s.header.step), s);   // realtime: bridge lost
  }

  // Lockstep: step k once its force is in, or without it (zero force) once the bridge is lost
  // or the force is late beyond the input timeout.
  void try_step(bool timed_out) {
    if (!latest_state || latest_state->header.step <= done_step) return;
    const long long k = latest_state->header.step;
    const bool have = wrenches.complete(k);
    if (!have && wrench_live.live() && !timed_out) return;
    evaluate(k);
    produce(have ? wrenches.take(k).front() : zero_force(k), *latest_state);
    wrenches.drop_before(k + 1);
  }

  void evaluate(long long k) {
    if (const auto t = wrench_live.evaluate(k)) {
      ctx.report_transition(k, topics::human_wrench, t->now_live ? "zero-force" : "normal",
                            t->now_live ? "normal" : "zero-force", t->reason);
    }
  }

  void produce(msg::HumanWrench w, const msg::PlantState& s) {
    // The agents fly on their own, or this instance resumes after a restart (the position
    // controller coasted to rest meanwhile, where the vehicle is now): follow the vehicle.
    if (s.control_mode != 0 || resumed) stage.reanchor(s);
    resumed = false;
    if (!wrench_live.live()) w.force_n = w.torque_nm = {0.0, 0.0, 0.0};
    if (!lockstep && done_step >= 0) {
      // Realtime: a wrench lost on the way (best effort, newest sample only) would lose its
      // period of integration, and the push's displacement (the integral of F / C) with it.
      // Hold this force over the gap.
      for (long long k = done_step + 1; k < w.header.step && k <= done_step + kMaxCatchUpSteps; ++k) {
        msg::HumanWrench held = w;
        held.header.step = k;
        stage.step(held);
      }
    }
    msg::Reference r = stage.step(w);
    out.publish(r);
    msg::AdmittanceState st = stage.state_message(w.header.step);
    state_out.publish(st);
    done_step = w.header.step;
  }

  static msg::HumanWrench zero_force(long long k) {
    msg::HumanWrench w;
    w.header.step = k;
    return w;
  }

  /// Restart with state: resume the generator where the previous instance left it, at rest
  /// (the position controller held the last reference at rest meanwhile).
  void restore(msg::AdmittanceState st) {
    std::lock_guard lock(mutex);
    st.velocity_mps = st.filtered_force_n = {0.0, 0.0, 0.0};
    stage.restore(st);
    resumed = true;
    ctx.log().warn("resuming from the published state of step {}: position [{}, {}, {}]", st.header.step,
                   st.position_m[0], st.position_m[1], st.position_m[2]);
  }

  /// The service's main thread: decides a pending lockstep step without its force once the
  /// input timeout has passed.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    deadline.run(
        lock, [this] { return ctx.stop_requested(); },
        [this] { return lockstep && latest_state && latest_state->header.step > done_step && wrench_live.established(); },
        [this] { try_step(true); });
  }

  runtime::ServiceContext& ctx;
  const control::FailsafeParams fs;
  const bool lockstep;
  std::mutex mutex;
  chain::AdmittanceStage stage;
  runtime::InputLiveness wrench_live;
  runtime::StepInbox<msg::HumanWrench> wrenches;
  std::optional<msg::PlantState> latest_state;
  runtime::Publisher<msg::Reference> out;
  runtime::Publisher<msg::AdmittanceState> state_out;
  runtime::StepDeadline deadline;
  long long done_step = -1;
  bool resumed = false;   // restored from a predecessor's state: re-anchor at the first step
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("admittance", "tandem-admittance: turn the human wrench into the reference trajectory");
  svc.require_scenario();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Admittance>(ctx);
    if (auto previous = runtime::read_last<msg::AdmittanceState>(ctx, topics::admittance_state)) a->restore(*previous);
    ctx.subscribe<msg::HumanWrench>(topics::human_wrench, 1, [a](const msg::HumanWrench& w, const bus::SampleInfo&) { a->on_wrench(w); });
    ctx.subscribe<msg::PlantState>(topics::state, 1, [a](const msg::PlantState& s, const bus::SampleInfo&) { a->on_state(s); });
    if (!ctx.wait_ready()) return;
    a->run_until_stopped();
  });
}
