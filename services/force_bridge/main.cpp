// tandem-force-bridge: the force-torque sensors' raw readings and the state -> the estimated
// human wrench (world frame). Once tared it publishes its tare (TRANSIENT_LOCAL); a restarted
// bridge resumes with it (docs/failsafe.md). Wiring only; the estimator is chain::ForceBridgeStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/step_inbox.hpp"

using namespace tandem;
using runtime::topics::ft_raw;
using runtime::topics::human_wrench;
using runtime::topics::state;

namespace {
struct Bridge {
  explicit Bridge(runtime::ServiceContext& ctx)
      : ctx(ctx),
        stage(ctx.params()),
        readings(ctx.params().controller_model.uav_count()),
        // Its readers: the admittance, and the failsafes that follow the person (the position
        // controller, every agent). Ready only once all are matched: a reader still unmatched
        // at step 0 would miss the wrench it waits for.
        out(ctx.publisher<msg::HumanWrench>(human_wrench, 2 + ctx.params().controller_model.uav_count())),
        tare_out(ctx.publisher<msg::BridgeState>(runtime::topics::bridge_state, 0)) {}

  // Both inputs of a step come from the plant's same tick; compute once both are complete.
  // The newest complete step, older ones dropped: in lockstep there is only one pending step
  // (the next comes after this one's answer), except for a restarted bridge, whose first step
  // may lack a sensor's reading that was sent before it subscribed.
  void try_step() {
    const auto k = readings.newest_complete();
    if (!k || !readings.complete(*k) || !states.complete(*k)) return;
    const auto ft = readings.take(*k);
    const auto s = states.take(*k);
    const bool was_tared = stage.tared();
    msg::HumanWrench w = stage.step(ft, s.front());
    out.publish(w);
    if (stage.tared() && !was_tared) {
      msg::BridgeState tare = stage.tare_message(*k);
      tare_out.publish(tare);
    }
  }

  void restore(const msg::BridgeState& tare) {
    std::lock_guard lock(mutex);
    stage.restore(tare);
    ctx.log().warn("resuming with the tare published at step {}", tare.header.step);
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::ForceBridgeStage stage;
  runtime::StepInbox<msg::FtRaw> readings;
  runtime::StepInbox<msg::PlantState> states;
  runtime::Publisher<msg::HumanWrench> out;
  runtime::Publisher<msg::BridgeState> tare_out;
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("force-bridge", "tandem-force-bridge: estimate the human wrench from the force-torque sensors");
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto b = std::make_shared<Bridge>(ctx);
    if (auto previous = runtime::read_last<msg::BridgeState>(ctx, runtime::topics::bridge_state)) b->restore(*previous);
    ctx.subscribe<msg::FtRaw>(ft_raw, 1, [b](const msg::FtRaw& r, const bus::SampleInfo&) {
      std::lock_guard lock(b->mutex);
      if (!b->readings.put(r, r.sensor_id)) b->ctx.reject(ft_raw, "stale, repeated or unknown sensor id " + std::to_string(r.sensor_id));
      b->try_step();
    });
    ctx.subscribe<msg::PlantState>(state, 1, [b](const msg::PlantState& s, const bus::SampleInfo&) {
      std::lock_guard lock(b->mutex);
      if (!b->states.put(s)) b->ctx.reject(state, "stale or repeated step " + std::to_string(s.header.step));
      b->try_step();
    });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
