// Writers and readers on the Cyclone C API.
#include "tandem/bus/wait.hpp"
#include <dds/ddsi/ddsi_serdata.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "cyclone_backend.hpp"

namespace tandem::bus::cyclonedds {

namespace {

int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

dds_duration_t to_timeout(Duration timeout) {
  if (timeout <= Duration::zero()) return 0;
  return static_cast<dds_duration_t>(std::min<Duration::rep>(timeout.count(), DDS_INFINITY));
}

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};

// ---------------------------------------------------------------------------------------------

class CycloneWriter final : public RawWriter {
 public:
  CycloneWriter(std::shared_ptr<ParticipantCore> core, const std::string& topic, const CycloneType& type,
                const Qos& qos)
      : core_(std::move(core)), topic_(topic), type_(type) {
    std::unique_ptr<dds_qos_t, QosDeleter> q(make_qos(qos, /*for_writer=*/true, topic));
    writer_ = dds_create_writer(core_->participant(), core_->topic(topic, type), q.get(), nullptr);
    if (writer_ < 0) fail("cannot create a Cyclone DDS writer on topic '" + topic_ + "'" + core_->security_hint(), writer_);
  }
  ~CycloneWriter() override { dds_delete(writer_); }

  void write(const void* sample) override {
    const dds_return_t rc = type_.write(writer_, sample);
    if (rc < 0) {
      fail("dds_write of a " + std::string(type_.type_name) + " on topic '" + topic_ +
               "' failed (a timeout means a reliable reader did not acknowledge for 1 s)",
           rc);
    }
  }

  WriterStatus status() const override {
    WriterStatus s;
    dds_publication_matched_status_t matched{};
    if (dds_get_publication_matched_status(writer_, &matched) == DDS_RETCODE_OK) {
      s.matched_readers = static_cast<int>(matched.current_count);
    }
    // total_count is cumulative: reading the status resets only the *_change fields.
    dds_offered_deadline_missed_status_t deadline{};
    if (dds_get_offered_deadline_missed_status(writer_, &deadline) == DDS_RETCODE_OK) {
      s.deadline_missed = deadline.total_count;
    }
    return s;
  }

  bool wait_for_readers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_readers; }, count, timeout);
  }

  void set_ownership_strength(int32_t strength) override {
    std::unique_ptr<dds_qos_t, QosDeleter> q(dds_create_qos());
    dds_qset_ownership_strength(q.get(), strength);
    const dds_return_t rc = dds_set_qos(writer_, q.get());
    if (rc != DDS_RETCODE_OK) {
      fail("Cyclone DDS refused ownership strength " + std::to_string(strength) + " for the writer on topic '" +
               topic_ + "' (expected a changeable OWNERSHIP_STRENGTH)",
           rc);
    }
  }

 private:
  std::shared_ptr<ParticipantCore> core_;
  std::string topic_;
  const CycloneType& type_;
  dds_entity_t writer_ = 0;
};

// ---------------------------------------------------------------------------------------------

class CycloneReader final : public RawReader {
 public:
  CycloneReader(std::shared_ptr<ParticipantCore> core, const std::string& topic, const CycloneType& type,
                const Qos& qos)
      : core_(std::move(core)), topic_(topic), type_(type) {
    std::unique_ptr<dds_qos_t, QosDeleter> q(make_qos(qos, /*for_writer=*/false, topic));
    const dds_entity_t t = core_->topic(topic, type);
    // The status listeners are installed at creation, so that no event before the first
    // status() call is missed; the totals are kept here because Cyclone's *_change fields are
    // reset by every listener call and every status read.
    listener_ = dds_create_listener(this);
    dds_lset_liveliness_changed(listener_, &CycloneReader::on_liveliness_changed);
    dds_lset_requested_deadline_missed(listener_, &CycloneReader::on_deadline_missed);
    dds_lset_sample_lost(listener_, &CycloneReader::on_sample_lost);
    reader_ = dds_create_reader(core_->participant(), t, q.get(), listener_);
    if (reader_ < 0) {
      dds_delete_listener(listener_);
      fail("cannot create a Cyclone DDS reader on topic '" + topic_ + "'" + core_->security_hint(), reader_);
    }
  }

  ~CycloneReader() override {
    // Deleting the reader waits for listener calls in progress, so `this` stays valid for them;
    // but a take() in such a call fails once the deletion has begun (see take()).
    closing_.store(true);
    if (waitset_ > 0) dds_delete(waitset_);
    dds_delete(reader_);
    dds_delete_listener(listener_);
  }

  bool take(void* sample, SampleInfo* info) override {
    for (;;) {
      void* samples[1] = {nullptr};   // null: Cyclone lends its own sample
      dds_sample_info_t infos[1];
      const dds_return_t n = dds_take(reader_, samples, infos, 1, 1);
      if (n < 0) {
        // A data callback still running while the reader is deleted: no more data, not an
        // error (it would escape into Cyclone's thread and end the process).
        if (closing_.load()) return false;
        fail("dds_take on topic '" + topic_ + "' failed", n);
      }
      if (n == 0) return false;
      struct Loan {
        dds_entity_t reader;
        void** samples;
        int32_t n;
        ~Loan() { dds_return_loan(reader, samples, n); }
      } loan{reader_, samples, n};
      // Instance state changes (a writer gone, an instance disposed) come as samples without
      // data: not a message.
      if (!infos[0].valid_data) continue;
      type_.from_c(samples[0], sample);
      if (info) {
        info->source_timestamp_ns = infos[0].source_timestamp;
        info->reception_ns = realtime_ns();
      }
      return true;
    }
  }

  bool take_serialized(std::vector<std::uint8_t>& bytes, SampleInfo* info) override {
    for (;;) {
      struct ddsi_serdata* data = nullptr;
      dds_sample_info_t infos[1];
      const dds_return_t n = dds_takecdr(reader_, &data, 1, infos, DDS_ANY_STATE);
      if (n < 0) {
        if (closing_.load()) return false;
        fail("dds_takecdr on topic '" + topic_ + "' failed", n);
      }
      if (n == 0) return false;
      struct Ref {
        struct ddsi_serdata* data;
        ~Ref() { ddsi_serdata_unref(data); }
      } ref{data};
      if (!infos[0].valid_data) continue;
      // The serdata as received: the encapsulation header and the CDR that followed it.
      const uint32_t size = ddsi_serdata_size(data);
      bytes.resize(size);
      ddsi_serdata_to_ser(data, 0, size, bytes.data());
      if (info) {
        info->source_timestamp_ns = infos[0].source_timestamp;
        info->reception_ns = realtime_ns();
      }
      return true;
    }
  }

  bool wait(Duration timeout) override {
    std::call_once(waitset_once_, [this] {
      waitset_ = dds_create_waitset(core_->participant());
      if (waitset_ < 0) fail("cannot create a waitset for topic '" + topic_ + "'", waitset_);
      const dds_entity_t cond = dds_create_readcondition(reader_, DDS_ANY_STATE);
      if (cond < 0) fail("cannot create a read condition for topic '" + topic_ + "'", cond);
      const dds_return_t rc = dds_waitset_attach(waitset_, cond, cond);
      if (rc < 0) fail("cannot attach the read condition of topic '" + topic_ + "'", rc);
    });
    const dds_return_t n = dds_waitset_wait(waitset_, nullptr, 0, to_timeout(timeout));
    if (n < 0) fail("dds_waitset_wait on topic '" + topic_ + "' failed", n);
    return n > 0;
  }

  void set_on_data(std::function<void()> callback) override {
    if (on_data_) throw BusError("topic '" + topic_ + "': set_on_data called twice: expected at most once");
    on_data_ = std::move(callback);
    dds_lset_data_available(listener_, &CycloneReader::on_data_available);
    // Replaces the listener as a whole; the status callbacks are in it as well.
    const dds_return_t rc = dds_set_listener(reader_, listener_);
    if (rc < 0) fail("cannot install the data listener on topic '" + topic_ + "'", rc);
  }

  ReaderStatus status() const override {
    ReaderStatus s;
    dds_subscription_matched_status_t matched{};
    if (dds_get_subscription_matched_status(reader_, &matched) == DDS_RETCODE_OK) {
      s.matched_writers = static_cast<int>(matched.current_count);
    }
    dds_liveliness_changed_status_t live{};
    if (dds_get_liveliness_changed_status(reader_, &live) == DDS_RETCODE_OK) {
      s.alive_writers = static_cast<int>(live.alive_count);
    }
    s.deadline_missed = deadline_missed_.load();
    s.liveliness_changes = liveliness_changes_.load();
    s.samples_lost = samples_lost_.load();
    return s;
  }

  bool wait_for_writers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_writers; }, count, timeout);
  }

 private:
  // Listener callbacks run on a Cyclone thread (the receive thread for remote writers, the
  // writing thread for writers in this process). Cyclone serialises them per reader.
  static void on_data_available(dds_entity_t, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    if (!self->on_data_) return;
    try {
      self->on_data_();
    } catch (const std::exception& e) {
      // An exception must not unwind through Cyclone's C threads (std::terminate): report it
      // and keep the middleware running, as the Fast DDS backend does.
      std::fprintf(stderr, "tandem bus (cyclonedds): data callback on topic '%s' threw: %s\n", self->topic_.c_str(),
                   e.what());
    }
  }
  static void on_liveliness_changed(dds_entity_t, const dds_liveliness_changed_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    // Every drop of alive_count is a writer leaving the alive set: its lease expired or it
    // was deleted. Computed from the counts, not from the *_change fields, so that status
    // reads in between cannot make it miss or repeat one.
    const uint32_t before = self->last_alive_.exchange(st.alive_count);
    if (st.alive_count < before) self->liveliness_changes_ += before - st.alive_count;
  }
  static void on_deadline_missed(dds_entity_t, const dds_requested_deadline_missed_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    uint64_t seen = self->deadline_missed_.load();
    while (st.total_count > seen && !self->deadline_missed_.compare_exchange_weak(seen, st.total_count)) {
    }
  }
  static void on_sample_lost(dds_entity_t, const dds_sample_lost_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    uint64_t seen = self->samples_lost_.load();
    while (st.total_count > seen && !self->samples_lost_.compare_exchange_weak(seen, st.total_count)) {
    }
  }

  std::shared_ptr<ParticipantCore> core_;
  std::string topic_;
  const CycloneType& type_;
  dds_listener_t* listener_ = nullptr;
  dds_entity_t reader_ = 0;
  std::once_flag waitset_once_;
  dds_entity_t waitset_ = 0;
  std::function<void()> on_data_;
  std::atomic<uint32_t> last_alive_{0};
  std::atomic<uint64_t> deadline_missed_{0};
  std::atomic<uint64_t> liveliness_changes_{0};
  std::atomic<uint64_t> samples_lost_{0};
  std::atomic<bool> closing_{false};   // set by the destructor before dds_delete
};

}  // namespace

std::unique_ptr<RawWriter> make_writer(std::shared_ptr<ParticipantCore> core, const std::string& topic,
                                       const CycloneType& type, const Qos& qos) {
  return std::make_unique<CycloneWriter>(std::move(core), topic, type, qos);
}

std::unique_ptr<RawReader> make_reader(std::shared_ptr<ParticipantCore> core, const std::string& topic,
                                       const CycloneType& type, const Qos& qos) {
  return std::make_unique<CycloneReader>(std::move(core), topic, type, qos);
}

}  // namespace tandem::bus::cyclonedds
