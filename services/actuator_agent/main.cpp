// tandem-actuator-agent --uav K: this quadrotor's slice of u_d* -> its four rotor speeds.
// Wiring only; the mixer is chain::AgentStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"

using namespace tandem;
using runtime::topics::allocation;
using runtime::topics::rotor_cmd;
using runtime::topics::state;

namespace {
struct Agent {
  Agent(runtime::ServiceContext& ctx, int uav)
      : ctx(ctx), stage(ctx.params(), uav), out(ctx.publisher<msg::RotorCmd>(rotor_cmd, 1)) {}

  void on_allocation(const msg::Allocation& a) {
    // The allocation topic carries every UAV's instance; this agent takes only its own.
    if (a.uav_id != stage.uav_id()) return;
    std::lock_guard lock(mutex);
    if (a.header.step <= last_step) {
      ctx.reject(allocation, "out of order: step " + std::to_string(a.header.step) + " after " + std::to_string(last_step));
      return;
    }
    last_step = a.header.step;
    msg::RotorCmd c = stage.step(a);
    out.publish(c);
  }
  void on_state(const msg::PlantState& s) {
    std::lock_guard lock(mutex);
    latest_state = s;   // kept for the local emergency controller
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AgentStage stage;
  runtime::Publisher<msg::RotorCmd> out;
  long long last_step = -1;
  std::optional<msg::PlantState> latest_state;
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
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
