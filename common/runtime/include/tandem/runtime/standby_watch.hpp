// Hot standby: whether a backup's primary is behind (docs/failsafe.md, "Takeover").
//
// A backup cannot ask DDS whether its primary is gone: a Fast DDS 2.9 reader reports a killed
// writer not alive only after 12-22 s. It can watch its own first standby topic instead, with a
// reader like its consumers': that reader delivers the owner's samples. While the primary
// lives, the primary's sample of every step the backup published arrives too; once it is dead,
// a Fast DDS reader delivers nothing (it keeps the dead owner) and a Cyclone DDS reader
// delivers the backup's own samples. So the primary is behind when the newest step another
// writer delivered is older than the newest step the backup published. Pure bookkeeping: the
// caller says what it published and what its watch reader took.
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <utility>

namespace tandem::runtime {

class StandbyWatch {
 public:
  /// This instance publishes a sample of `step` with source time `stamp_ns` (call it before
  /// the write: a middleware may deliver the sample to the watch inside the write).
  void own(int64_t step, int64_t stamp_ns) {
    std::lock_guard lock(mutex_);
    own_.emplace_back(step, stamp_ns);
    if (own_.size() > kKeep) own_.pop_front();
    if (step > own_newest_) own_newest_ = step;
  }
  /// The watch reader took a sample: another writer's unless it is one this instance published.
  void seen(int64_t step, int64_t stamp_ns) {
    std::lock_guard lock(mutex_);
    for (const auto& mine : own_) {
      if (mine.first == step && mine.second == stamp_ns) return;
    }
    if (step > other_newest_) other_newest_ = step;
  }
  /// This instance published a step that no other writer has delivered.
  bool primary_behind() const {
    std::lock_guard lock(mutex_);
    return own_newest_ > other_newest_;
  }

 private:
  static constexpr std::size_t kKeep = 256;   // own samples remembered (repeats included)
  mutable std::mutex mutex_;
  std::deque<std::pair<int64_t, int64_t>> own_;
  int64_t own_newest_ = -1, other_newest_ = -1;
};

}  // namespace tandem::runtime
