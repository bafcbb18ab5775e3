// tandem-allocator: the total wrench command -> u_d*, one Allocation sample per UAV (keyed by
// UAV id). Runs as a hot-standby pair with --role primary|backup (docs/failsafe.md); the
// allocation is stateless. Wiring only; the allocation is chain::AllocatorStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/standby.hpp"

using namespace tandem;
using runtime::topics::allocation;
using runtime::topics::wrench_cmd;

namespace {
struct Allocator {
  explicit Allocator(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params()), out(ctx.publisher<msg::Allocation>(allocation, stage.uav_count())),
        standby(ctx, mutex) {}

  void on_wrench(const msg::WrenchCmd& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= last_step) {
      ctx.reject(wrench_cmd, "out of order: step " + std::to_string(w.header.step) + " after " + std::to_string(last_step));
      return;
    }
    last_step = w.header.step;
    auto slices = stage.step(w);
    for (msg::Allocation& a : slices) out.publish(a);
    standby.published([this, slices]() mutable {
      for (msg::Allocation& a : slices) out.publish(a);
    });
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AllocatorStage stage;
  runtime::Publisher<msg::Allocation> out;
  long long last_step = -1;
  runtime::StandbyRepublisher standby;   // last: its thread stops before the rest goes
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("allocator", "tandem-allocator: weighted pseudo-inverse allocation to the quadrotors");
  svc.enable_standby();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Allocator>(ctx);
    ctx.subscribe<msg::WrenchCmd>(wrench_cmd, 1, [a](const msg::WrenchCmd& w, const bus::SampleInfo&) { a->on_wrench(w); });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
