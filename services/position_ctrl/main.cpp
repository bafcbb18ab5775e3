// tandem-position-ctrl: reference + state -> attitude setpoint (U_th, Phi_c and derivatives).
// Wiring only; the controller is chain::PositionStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using runtime::topics::reference;
using runtime::topics::setpoint;
using runtime::topics::state;

namespace {
struct Position {
  explicit Position(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params()), out(ctx.publisher<msg::AttitudeSetpoint>(setpoint, 2)) {}

  // Lockstep: step k from reference k and state k. Realtime: on every state, with the newest
  // reference.
  void try_step() {
    if (ctx.mode() == runtime::Mode::lockstep) {
      const auto k = states.oldest();
      if (!k || !states.complete(*k) || !references.complete(*k)) return;
      const auto r = references.take(*k);
      compute(r.front(), states.take(*k).front());
    } else {
      const auto k = states.newest_complete();
      if (const auto kr = references.newest_complete()) latest_reference = references.take(*kr).front();
      if (!k || !latest_reference) return;
      compute(*latest_reference, states.take(*k).front());
    }
  }
  void compute(const msg::Reference& r, const msg::PlantState& s) {
    msg::AttitudeSetpoint sp = stage.step(r, s);
    out.publish(sp);
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::PositionStage stage;
  runtime::StepInbox<msg::Reference> references;
  runtime::StepInbox<msg::PlantState> states;
  std::optional<msg::Reference> latest_reference;
  runtime::Publisher<msg::AttitudeSetpoint> out;
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("position-ctrl", "tandem-position-ctrl: adaptive backstepping position controller");
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto p = std::make_shared<Position>(ctx);
    ctx.subscribe<msg::Reference>(reference, 1, [p](const msg::Reference& r, const bus::SampleInfo&) {
      std::lock_guard lock(p->mutex);
      if (!p->references.put(r)) p->ctx.reject(reference, "stale or repeated step " + std::to_string(r.header.step));
      p->try_step();
    });
    ctx.subscribe<msg::PlantState>(state, 1, [p](const msg::PlantState& s, const bus::SampleInfo&) {
      std::lock_guard lock(p->mutex);
      if (!p->states.put(s)) p->ctx.reject(state, "stale or repeated step " + std::to_string(s.header.step));
      p->try_step();
    });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
