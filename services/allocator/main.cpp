// tandem-allocator: the total wrench command -> u_d*, one Allocation sample per UAV, each on
// that UAV's own slice topic (tandem/allocation/uav<i>), so that an agent receives only its
// own. Runs as a hot-standby pair with --role primary|backup (docs/failsafe.md); the
// allocation is stateless. Wiring only; the allocation is chain::AllocatorStage.
#include <mutex>
#include <vector>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/runtime/standby.hpp"

using namespace tandem;
using runtime::topics::allocation_slice;
using runtime::topics::wrench_cmd;

namespace {
struct Allocator {
  explicit Allocator(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params()), slices(slice_writers(ctx, stage.uav_count())), standby(ctx, mutex) {}

  // One writer per UAV, each ready once its agent is matched: an agent still unmatched at
  // step 0 would miss the allocation it waits for.
  static std::vector<runtime::Publisher<msg::Allocation>> slice_writers(runtime::ServiceContext& ctx, int uav_count) {
    std::vector<runtime::Publisher<msg::Allocation>> out;
    for (int uav = 1; uav <= uav_count; ++uav) out.push_back(ctx.publisher<msg::Allocation>(allocation_slice(uav), 1));
    return out;
  }

  void publish(msg::Allocation& a) { slices.at(static_cast<std::size_t>(a.uav_id) - 1).publish(a); }

  void on_wrench(const msg::WrenchCmd& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= last_step) {
      ctx.reject(wrench_cmd, "out of order: step " + std::to_string(w.header.step) + " after " + std::to_string(last_step));
      return;
    }
    last_step = w.header.step;
    auto allocations = stage.step(w);
    for (msg::Allocation& a : allocations) publish(a);
    standby.published([this, allocations]() mutable {
      for (msg::Allocation& a : allocations) publish(a);
    });
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AllocatorStage stage;
  std::vector<runtime::Publisher<msg::Allocation>> slices;   // UAV i's at i - 1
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
