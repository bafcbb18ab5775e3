// A person's live push (topic tandem/human_force_cmd): which force acts at the grip in each
// plant step. A command holds for its hold time from the first step after it arrived, or until
// a newer one replaces it; a hold of 0 releases. The plant adds the result to the scenario's
// pulses. Commands that are not physical (non-finite) are rejected with the reason; a force
// above max_force_n is applied at that magnitude along it and a hold above max_hold_s is cut
// (both "limited", with the reason). docs/monitoring.md, "Push it yourself".
#pragma once

#include <optional>
#include <string>

#include "tandem/control/params.hpp"

namespace tandem::control {

class LivePush {
 public:
  enum class Verdict { accepted, limited, rejected };
  struct Outcome {
    Verdict verdict = Verdict::accepted;
    std::string reason;   // empty when accepted
  };

  /// dt_s: the plant's step.
  LivePush(const LivePushParams& params, double dt_s);

  /// What came and what was applied (summary.json live_push).
  struct Counts {
    long long commands = 0, limited = 0, rejected = 0;
    Vec3 impulse_ns = Vec3::Zero();   // the applied force, integrated over the steps asked
  };

  /// A command that arrived now; it acts from the next force_at() on.
  Outcome command(const Vec3& force_n, double hold_s);
  /// The live force during `step` (steps only increase from call to call; each step asked once).
  Vec3 force_at(long long step);
  const Counts& counts() const { return counts_; }

 private:
  Outcome judge(const Vec3& force_n, double hold_s);   // command() without the counting
  LivePushParams params_;
  double dt_s_;
  std::optional<std::pair<Vec3, long long>> pending_;   // force, hold in steps
  Vec3 force_ = Vec3::Zero();
  long long until_step_ = -1;                          // exclusive
  Counts counts_;
};

}  // namespace tandem::control
