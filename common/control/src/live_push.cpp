#include "tandem/control/live_push.hpp"

#include <cmath>
#include <cstdio>

namespace tandem::control {

namespace {
std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

LivePush::LivePush(const LivePushParams& params, double dt_s) : params_(params), dt_s_(dt_s) {}

LivePush::Outcome LivePush::command(const Vec3& force_n, double hold_s) {
  ++counts_.commands;
  const Outcome outcome = judge(force_n, hold_s);
  if (outcome.verdict == Verdict::rejected) ++counts_.rejected;
  if (outcome.verdict == Verdict::limited) ++counts_.limited;
  return outcome;
}

LivePush::Outcome LivePush::judge(const Vec3& force_n, double hold_s) {
  if (!force_n.allFinite()) {
    return {Verdict::rejected, "force_n = [" + number(force_n.x()) + ", " + number(force_n.y()) + ", " +
                                   number(force_n.z()) + "]: expected finite components (N)"};
  }
  if (!std::isfinite(hold_s) || hold_s < 0.0) {
    return {Verdict::rejected, "hold_s = " + number(hold_s) + ": expected a finite hold >= 0 (s)"};
  }
  Outcome outcome;
  Vec3 force = force_n;
  const double magnitude = force.norm();
  if (magnitude > params_.max_force_n) {
    force *= params_.max_force_n / magnitude;
    outcome = {Verdict::limited, "|force_n| = " + number(magnitude) + " N above plant.live_push.max_force_n " +
                                     number(params_.max_force_n) + " N: applied at " + number(params_.max_force_n) + " N along it"};
  }
  double hold = hold_s;
  if (hold > params_.max_hold_s) {
    hold = params_.max_hold_s;
    const std::string cut = "hold_s = " + number(hold_s) + " s above plant.live_push.max_hold_s " + number(params_.max_hold_s) + " s: cut to it";
    outcome = {Verdict::limited, outcome.reason.empty() ? cut : outcome.reason + "; " + cut};
  }
  pending_ = std::make_pair(force, static_cast<long long>(std::llround(hold / dt_s_)));
  return outcome;
}

Vec3 LivePush::force_at(long long step) {
  if (pending_) {
    force_ = pending_->first;
    until_step_ = step + pending_->second;
    pending_.reset();
  }
  const Vec3 force = step < until_step_ ? force_ : Vec3::Zero();
  counts_.impulse_ns += force * dt_s_;
  return force;
}

}  // namespace tandem::control
