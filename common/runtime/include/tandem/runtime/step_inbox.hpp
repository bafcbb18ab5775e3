// Samples of one input, grouped by control step (and by id for keyed inputs such as the
// per-sensor readings or per-UAV commands). A lockstep consumer computes step k only once
// every input holds a complete step k; a realtime consumer uses the newest complete step.
#pragma once

#include <map>
#include <optional>
#include <vector>

namespace tandem::runtime {

template <class T>
class StepInbox {
 public:
  /// `ids_per_step` distinct ids (1..n) make a step complete; 1 for unkeyed inputs (id 0).
  explicit StepInbox(int ids_per_step = 1) : ids_per_step_(ids_per_step) {}

  /// Stores a sample; returns false (and ignores it) if its step was already consumed or the
  /// id is out of range or repeated for that step.
  bool put(const T& sample, int id = 0) {
    const long long step = sample.header.step;
    if (consumed_ && step <= *consumed_) return false;
    const int slot = ids_per_step_ == 1 ? 0 : id - 1;
    if (slot < 0 || slot >= ids_per_step_) return false;
    auto& entry = pending_[step];
    if (entry.samples.empty()) entry.samples.resize(ids_per_step_);
    if (entry.samples[slot]) return false;
    entry.samples[slot] = sample;
    ++entry.count;
    return true;
  }

  bool complete(long long step) const {
    auto it = pending_.find(step);
    return it != pending_.end() && it->second.count == ids_per_step_;
  }

  /// True if the sample of `id` for `step` has arrived.
  bool has(long long step, int id = 0) const {
    auto it = pending_.find(step);
    const int slot = ids_per_step_ == 1 ? 0 : id - 1;
    return it != pending_.end() && slot >= 0 && slot < ids_per_step_ && it->second.samples[slot].has_value();
  }

  /// The oldest step held (complete or not).
  std::optional<long long> oldest() const {
    if (pending_.empty()) return std::nullopt;
    return pending_.begin()->first;
  }

  /// The newest complete step.
  std::optional<long long> newest_complete() const {
    for (auto it = pending_.rbegin(); it != pending_.rend(); ++it) {
      if (it->second.count == ids_per_step_) return it->first;
    }
    return std::nullopt;
  }

  /// Takes the samples of a complete step (ordered by id) and forgets it and every older step.
  std::vector<T> take(long long step) {
    std::vector<T> out;
    auto it = pending_.find(step);
    if (it != pending_.end()) {
      out.reserve(ids_per_step_);
      for (auto& s : it->second.samples) out.push_back(*s);
    }
    pending_.erase(pending_.begin(), pending_.upper_bound(step));
    consumed_ = step;
    return out;
  }

  /// Takes whatever samples of `step` have arrived (one optional per id) and forgets it and
  /// every older step.
  std::vector<std::optional<T>> take_available(long long step) {
    std::vector<std::optional<T>> out(ids_per_step_);
    if (auto it = pending_.find(step); it != pending_.end()) out = it->second.samples;
    pending_.erase(pending_.begin(), pending_.upper_bound(step));
    consumed_ = step;
    return out;
  }

  /// Forgets every step older than `step` (realtime: incomplete old steps are dropped).
  size_t drop_before(long long step) {
    size_t dropped = 0;
    while (!pending_.empty() && pending_.begin()->first < step) {
      pending_.erase(pending_.begin());
      ++dropped;
    }
    return dropped;
  }

  size_t pending_steps() const { return pending_.size(); }

 private:
  struct Entry {
    std::vector<std::optional<T>> samples;
    int count = 0;
  };
  int ids_per_step_;
  std::map<long long, Entry> pending_;
  std::optional<long long> consumed_;
};

}  // namespace tandem::runtime
