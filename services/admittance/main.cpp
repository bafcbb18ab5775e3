// tandem-admittance: the estimated human wrench -> the admittance reference, with the
// mission's take-off and landing. The plant state is its clock: if the force bridge is lost it
// reads the force-torque sensors itself (tandem/ft_raw, with the bridge's tare) and follows the
// person on its own estimate, or carries on with zero force (holding where the admittance comes
// to rest) if it has none; while the agents fly
// on their local controllers it follows the measured motion, so that hand-back is bumpless; each
// reference carries the generator's state, and a restarted instance resumes from the last one
// (the plant keeps it on tandem/admittance_state, docs/failsafe.md). Wiring only: the rules are chain::AdmittanceFailsafe.
#include <mutex>

#include "tandem/chain/failsafe.hpp"
#include "tandem/chain/lockstep_wait.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_deadline.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
struct Admittance {
  explicit Admittance(runtime::ServiceContext& ctx)
      : ctx(ctx), lockstep(ctx.mode() == runtime::Mode::lockstep), failsafe(ctx.params(), ctx.scenario(), !lockstep),
        readings(ctx.params().controller_model.uav_count()),
        out(ctx.publisher<msg::Reference>(topics::reference, 2)),
        deadline(chain::lockstep_wait_ms(ctx.deployment().lockstep_input_timeout_ms,
                                         chain::LockstepWaiter::admittance)) {}

  void on_wrench(const msg::HumanWrench& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= failsafe.done_step() && !lockstep) {
      return ctx.reject(topics::human_wrench, "out of order: step " + std::to_string(w.header.step) + " after " +
                                                  std::to_string(failsafe.done_step()));
    }
    if (lockstep && !wrenches.put(w)) return ctx.reject(topics::human_wrench, "stale or repeated step " + std::to_string(w.header.step));
    failsafe.saw_wrench(w.header.step);
    if (lockstep) return try_step(false);
    if (latest_state) produce(&w, *latest_state);   // realtime: as the force arrives
  }

  // The sensors' raw readings: the admittance's own estimate, beside the bridge's.
  void on_reading(const msg::FtRaw& r) {
    std::lock_guard lock(mutex);
    if (!readings.put(r, r.sensor_id)) return ctx.reject(topics::ft_raw, "stale, repeated or unknown sensor id " + std::to_string(r.sensor_id));
    if (lockstep) return try_step(false);
    observe_newest();
  }

  // Every step's readings once they and their state are in (realtime: the newest such step).
  void observe_newest() {
    const auto k = readings.newest_complete();
    if (!k || !latest_state || latest_state->header.step != *k) return;
    failsafe.observe(readings.take(*k), *latest_state);
  }

  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    if (latest_state && s.header.step <= latest_state->header.step) return ctx.reject(topics::state, "out of order");
    latest_state = s;
    if (lockstep) {
      deadline.start();
      return try_step(false);
    }
    observe_newest();
    failsafe.evaluate(s.header.step);
    report();
    if (!failsafe.live()) produce(nullptr, s);   // realtime: bridge lost, own estimate or zero force
  }

  // Lockstep: step k once its force is in, or without it (the own estimate from the step's
  // readings, or zero force) once the bridge is lost or the force is late beyond the input
  // timeout. The readings are waited for only when the force is missing and readings have come
  // before (the plant sends them with the state; a reader that joined late missed the first).
  void try_step(bool timed_out) {
    if (!latest_state || latest_state->header.step <= failsafe.done_step()) return;
    const long long k = latest_state->header.step;
    const bool have = wrenches.complete(k);
    if (!have && failsafe.live() && !timed_out) return;
    if (!have && readings_seen && !readings.complete(k) && !timed_out) return;
    if (readings.complete(k)) {
      failsafe.observe(readings.take(k), *latest_state);
      readings_seen = true;
    }
    readings.drop_before(k + 1);
    failsafe.evaluate(k);
    report();
    std::optional<msg::HumanWrench> w;
    if (have) w = wrenches.take(k).front();
    produce(w ? &*w : nullptr, *latest_state);
    wrenches.drop_before(k + 1);
  }

  void produce(const msg::HumanWrench* w, const msg::PlantState& s) {
    msg::Reference r = failsafe.produce(w, s, !lockstep);
    out.publish(r);
  }
  void report() {
    for (const chain::Transition& t : failsafe.transitions().take()) ctx.report_transition(t);
  }

  void restore_tare(const msg::BridgeState& tare) {
    std::lock_guard lock(mutex);
    failsafe.restore_tare(tare);
  }

  /// Restart with state: resume the generator where the previous instance's last reference left
  /// it, at rest (the position controller held the last reference at rest meanwhile).
  void restore(const msg::Reference& last) {
    std::lock_guard lock(mutex);
    failsafe.resume(last);
    ctx.log().warn("resuming from the reference of step {}: position [{}, {}, {}]", last.header.step,
                   last.admittance_position_m[0], last.admittance_position_m[1], last.admittance_position_m[2]);
  }

  /// The service's main thread: decides a pending lockstep step without its force once the
  /// input timeout has passed.
  void run_until_stopped() {
    std::unique_lock lock(mutex);
    deadline.run(
        lock, [this] { return ctx.stop_requested(); },
        [this] { return lockstep && latest_state && latest_state->header.step > failsafe.done_step() && failsafe.established(); },
        [this] { try_step(true); });
  }

  runtime::ServiceContext& ctx;
  const bool lockstep;
  std::mutex mutex;
  chain::AdmittanceFailsafe failsafe;
  runtime::StepInbox<msg::HumanWrench> wrenches;
  runtime::StepInbox<msg::FtRaw> readings;
  bool readings_seen = false;   // a complete step of readings arrived once
  std::optional<msg::PlantState> latest_state;
  runtime::Publisher<msg::Reference> out;
  runtime::StepDeadline deadline;
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("admittance", "tandem-admittance: turn the human wrench into the reference trajectory");
  svc.require_scenario();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Admittance>(ctx);
    if (auto previous = runtime::read_last<msg::Reference>(ctx, topics::admittance_state)) a->restore(*previous);
    if (auto tare = runtime::read_last<msg::BridgeState>(ctx, topics::bridge_state)) a->restore_tare(*tare);
    ctx.subscribe<msg::HumanWrench>(topics::human_wrench, 1, [a](const msg::HumanWrench& w, const bus::SampleInfo&) { a->on_wrench(w); });
    ctx.subscribe<msg::PlantState>(topics::state, 1, [a](const msg::PlantState& s, const bus::SampleInfo&) { a->on_state(s); });
    ctx.subscribe<msg::FtRaw>(topics::ft_raw, 1, [a](const msg::FtRaw& r, const bus::SampleInfo&) { a->on_reading(r); });
    if (!ctx.wait_ready()) return;
    a->run_until_stopped();
  });
}
