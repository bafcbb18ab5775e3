// The background half of a recording writer (MCAP and rosbag2 SQLite alike): samples queue
// under the writer's lock as they arrive; a thread hands them to the writer's sink in batches
// of about 50 ms (no wake-up per sample: that cost the recorder a context switch per sample,
// 24 000 a second in lockstep); close drains what is left. The sink's first failure is kept
// (the file's metadata reports it), not thrown into the thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace tandem::record {

struct PendingSample {
  int topic_id;
  std::int64_t receive_ns, source_ns;
  std::vector<std::uint8_t> data;
};

class SampleBatches {
 public:
  using Sink = std::function<void(const std::vector<PendingSample>&)>;
  /// `mutex`: the writer's, which push() is called under.
  explicit SampleBatches(std::mutex& mutex) : mutex_(mutex) {}
  ~SampleBatches() { stop_and_drain(); }
  SampleBatches(const SampleBatches&) = delete;
  SampleBatches& operator=(const SampleBatches&) = delete;

  void start(Sink sink) {
    sink_ = std::move(sink);
    thread_ = std::thread([this] { loop(); });
  }
  /// The caller holds the writer's mutex.
  void push(PendingSample sample) { queue_.push_back(std::move(sample)); }
  /// Stops the thread and hands what is left to the sink on the calling thread (which holds
  /// no lock). Idempotent.
  void stop_and_drain() {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
      stopping_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
    std::vector<PendingSample> rest;
    {
      std::lock_guard lock(mutex_);
      rest.swap(queue_);
    }
    deliver(rest);
  }
  /// The sink's first failure; empty if none. Read after stop_and_drain().
  const std::string& error() const { return error_; }

 private:
  void deliver(std::vector<PendingSample>& batch) {
    if (!batch.empty() && sink_) {
      try {
        sink_(batch);
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex_);
        if (error_.empty()) error_ = e.what();
      }
    }
    batch.clear();
  }
  void loop() {
    std::vector<PendingSample> batch;
    std::unique_lock lock(mutex_);
    while (!stopping_) {
      wake_.wait_for(lock, std::chrono::milliseconds(50), [this] { return stopping_; });
      batch.swap(queue_);
      lock.unlock();
      deliver(batch);
      lock.lock();
    }
  }

  std::mutex& mutex_;
  std::condition_variable wake_;
  std::vector<PendingSample> queue_;
  bool stopping_ = false;
  std::string error_;
  Sink sink_;
  std::thread thread_;
};

}  // namespace tandem::record
