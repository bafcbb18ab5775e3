#include "tandem/chain/flight_replay.hpp"

#include "tandem/chain/stages.hpp"

namespace tandem::chain {

FlightReplay::FlightReplay(int uav_count, FlightLog& log, long long settle_steps)
    : uav_count_(uav_count), log_(log), settle_steps_(settle_steps),
      commands_(static_cast<std::size_t>(uav_count)), step_commands_(static_cast<std::size_t>(uav_count)) {}

FlightReplay::Pending* FlightReplay::pending_for(long long step) {
  if (step < next_step_) {
    ++counts_.late_samples;
    return nullptr;
  }
  Pending& p = pending_[step];
  if (p.commands.empty()) p.commands.resize(static_cast<std::size_t>(uav_count_));
  return &p;
}

// The first sample received of each step counts, as the plant takes the first of a step.
void FlightReplay::add(const msg::PlantState& s) {
  if (Pending* p = pending_for(s.header.step); p && !p->state) p->state = s;
  if (s.header.step > newest_state_step_) {
    newest_state_step_ = s.header.step;
    record_until(newest_state_step_ - settle_steps_);
  }
}
void FlightReplay::add(const msg::Reference& r) {
  if (Pending* p = pending_for(r.header.step); p && !p->reference) p->reference = r;
}
void FlightReplay::add(const msg::AttitudeSetpoint& sp) {
  if (Pending* p = pending_for(sp.header.step); p && !p->setpoint) p->setpoint = sp;
}
void FlightReplay::add(const msg::WrenchCmd& w) {
  if (Pending* p = pending_for(w.header.step); p && !p->wrench) p->wrench = w;
}
void FlightReplay::add(const msg::RotorCmd& c) {
  if (c.uav_id < 1 || c.uav_id > uav_count_) return;
  if (Pending* p = pending_for(c.header.step); p && !p->commands[c.uav_id - 1u]) p->commands[c.uav_id - 1u] = c;
}

void FlightReplay::finish() { record_until(newest_state_step_); }

void FlightReplay::record_until(long long last_step) {
  while (!pending_.empty() && pending_.begin()->first <= last_step) {
    auto node = pending_.extract(pending_.begin());
    Pending& p = node.mapped();
    const auto take = [this](auto& own, auto& newest) {
      if (own) newest = std::move(own);
      else if (newest) ++counts_.inputs_filled;
    };
    take(p.reference, reference_);
    take(p.setpoint, setpoint_);
    take(p.wrench, wrench_);
    for (std::size_t i = 0; i < commands_.size(); ++i) take(p.commands[i], commands_[i]);
    next_step_ = node.key() + 1;
    if (!p.state) {
      ++counts_.steps_without_state;
      continue;
    }
    static const msg::Reference kNoReference{};
    static const msg::AttitudeSetpoint kNoSetpoint{};
    static const msg::WrenchCmd kNoWrench{};
    for (std::size_t i = 0; i < commands_.size(); ++i) {
      step_commands_[i] = commands_[i].value_or(msg::RotorCmd{});
      step_commands_[i].uav_id = static_cast<std::uint8_t>(i + 1);
    }
    log_.record({*p.state, reference_ ? *reference_ : kNoReference, setpoint_ ? *setpoint_ : kNoSetpoint,
                 wrench_ ? *wrench_ : kNoWrench, step_commands_, to_vec3(p.state->human_force_n)});
    ++counts_.steps;
  }
}

}  // namespace tandem::chain
