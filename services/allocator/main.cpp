// tandem-allocator: the total wrench command -> u_d*, one Allocation sample per UAV (keyed by
// UAV id). Wiring only; the allocation is chain::AllocatorStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"

using namespace tandem;
using runtime::topics::allocation;
using runtime::topics::wrench_cmd;

namespace {
struct Allocator {
  explicit Allocator(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params()), out(ctx.publisher<msg::Allocation>(allocation, stage.uav_count())) {}

  void on_wrench(const msg::WrenchCmd& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= last_step) {
      ctx.reject(wrench_cmd, "out of order: step " + std::to_string(w.header.step) + " after " + std::to_string(last_step));
      return;
    }
    last_step = w.header.step;
    for (msg::Allocation& a : stage.step(w)) out.publish(a);
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AllocatorStage stage;
  runtime::Publisher<msg::Allocation> out;
  long long last_step = -1;
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("allocator", "tandem-allocator: weighted pseudo-inverse allocation to the quadrotors");
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Allocator>(ctx);
    ctx.subscribe<msg::WrenchCmd>(wrench_cmd, 1, [a](const msg::WrenchCmd& w, const bus::SampleInfo&) { a->on_wrench(w); });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
