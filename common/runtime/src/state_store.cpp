#include "tandem/runtime/state_store.hpp"

namespace tandem::runtime {

namespace {
template <class T>
std::shared_ptr<KeptState<T>> kept(ServiceContext& ctx, const std::string& topic) {
  auto state = std::make_shared<KeptState<T>>(ctx, topic);
  ctx.subscribe<T>(topic, 0, [state](const T& sample, const bus::SampleInfo&) { state->saw(sample); });
  return state;
}
}  // namespace

RestartStateStore::RestartStateStore(ServiceContext& ctx)
    : ctx_(ctx),
      position_(kept<msg::PositionCtrlState>(ctx, topics::position_ctrl_state)),
      admittance_(std::make_shared<KeptState<msg::Reference>>(ctx, topics::admittance_state)),
      bridge_(kept<msg::BridgeState>(ctx, topics::bridge_state)) {}

void RestartStateStore::keep(long long k) {
  // With hot standby the backup keeps the controller's state alive (EXCLUSIVE ownership).
  if (!ctx_.deployment().standby.enabled) position_->republish_if_quiet(k);
  admittance_->republish_if_quiet(k);
  bridge_->republish_if_quiet(k);
}

}  // namespace tandem::runtime
