// tandem-attitude-ctrl: attitude setpoint + state -> total wrench command [U_th, U_m].
// Runs as a hot-standby pair with --role primary|backup (docs/failsafe.md): the controller is
// stateless, so a backup on the same inputs computes the same commands. Wiring only; the
// controller is chain::AttitudeStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/standby.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using runtime::topics::setpoint;
using runtime::topics::state;
using runtime::topics::wrench_cmd;

namespace {
struct Attitude {
  explicit Attitude(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params()), out(ctx.publisher<msg::WrenchCmd>(wrench_cmd, 2)), standby(ctx, mutex) {}

  // Lockstep: step k from setpoint k and state k. Realtime: on every setpoint, with the newest
  // state.
  void try_step() {
    if (ctx.mode() == runtime::Mode::lockstep) {
      auto k = setpoints.oldest();
      // Started late (a backup joining a running chain): a setpoint whose state came before
      // this reader matched can never complete; states arrive in order.
      while (k && !states.complete(*k) && states.oldest() && *states.oldest() > *k) {
        setpoints.drop_before(*k + 1);
        k = setpoints.oldest();
      }
      if (!k || !setpoints.complete(*k) || !states.complete(*k)) return;
      const auto sp = setpoints.take(*k);
      compute(sp.front(), states.take(*k).front());
    } else {
      if (const auto ks = states.newest_complete()) latest_state = states.take(*ks).front();
      const auto k = setpoints.newest_complete();
      if (!k || !latest_state) return;
      compute(setpoints.take(*k).front(), *latest_state);
    }
  }
  void compute(const msg::AttitudeSetpoint& sp, const msg::PlantState& s) {
    msg::WrenchCmd w = stage.step(sp, s);
    out.publish(w);
    standby.published([this, w]() mutable { out.publish(w); });
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AttitudeStage stage;
  runtime::StepInbox<msg::AttitudeSetpoint> setpoints;
  runtime::StepInbox<msg::PlantState> states;
  std::optional<msg::PlantState> latest_state;
  runtime::Publisher<msg::WrenchCmd> out;
  runtime::StandbyRepublisher standby;   // last: its thread stops before the rest goes
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("attitude-ctrl", "tandem-attitude-ctrl: FNTSMC attitude controller");
  svc.enable_standby();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Attitude>(ctx);
    ctx.subscribe<msg::AttitudeSetpoint>(setpoint, 1, [a](const msg::AttitudeSetpoint& sp, const bus::SampleInfo&) {
      std::lock_guard lock(a->mutex);
      if (!a->setpoints.put(sp)) a->ctx.reject(setpoint, "stale or repeated step " + std::to_string(sp.header.step));
      a->try_step();
    });
    ctx.subscribe<msg::PlantState>(state, 1, [a](const msg::PlantState& s, const bus::SampleInfo&) {
      std::lock_guard lock(a->mutex);
      if (!a->states.put(s)) a->ctx.reject(state, "stale or repeated step " + std::to_string(s.header.step));
      a->try_step();
    });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
