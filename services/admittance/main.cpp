// tandem-admittance: the estimated human wrench -> the admittance reference, with the
// mission's take-off and landing. Wiring only; the generator is chain::AdmittanceStage.
#include <mutex>

#include "tandem/chain/stages.hpp"
#include "tandem/runtime/service.hpp"

using namespace tandem;
using runtime::topics::human_wrench;
using runtime::topics::reference;

namespace {
struct Admittance {
  explicit Admittance(runtime::ServiceContext& ctx)
      : ctx(ctx), stage(ctx.params(), ctx.scenario()), out(ctx.publisher<msg::Reference>(reference, 2)) {}

  void on_wrench(const msg::HumanWrench& w) {
    std::lock_guard lock(mutex);
    if (w.header.step <= last_step) {
      ctx.reject(human_wrench, "out of order: step " + std::to_string(w.header.step) + " after " + std::to_string(last_step));
      return;
    }
    last_step = w.header.step;
    msg::Reference r = stage.step(w);
    out.publish(r);
  }

  runtime::ServiceContext& ctx;
  std::mutex mutex;
  chain::AdmittanceStage stage;
  runtime::Publisher<msg::Reference> out;
  long long last_step = -1;
};
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("admittance", "tandem-admittance: turn the human wrench into the reference trajectory");
  svc.require_scenario();
  return svc.run(argc, argv, [](runtime::ServiceContext& ctx) {
    auto a = std::make_shared<Admittance>(ctx);
    ctx.subscribe<msg::HumanWrench>(human_wrench, 1, [a](const msg::HumanWrench& w, const bus::SampleInfo&) { a->on_wrench(w); });
    if (ctx.wait_ready()) ctx.wait_for_stop();
  });
}
