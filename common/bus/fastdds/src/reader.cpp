// A Fast DDS DataReader behind RawReader: samples taken and converted, or their serialized
// bytes captured (capturing_type.hpp); the listener's totals.
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <atomic>
#include <functional>

#include "capturing_type.hpp"
#include "fast_backend.hpp"
#include "tandem/bus/wait.hpp"

namespace tandem::bus::fastdds {

namespace {

// Keeps the totals the interface promises: Fast DDS hands the listener a status and then
// resets its "change" fields, so the totals are accumulated here.
class ReaderListener final : public dds::DataReaderListener {
 public:
  void on_data_available(dds::DataReader*) override {
    std::shared_ptr<const std::function<void()>> callback;
    {
      std::lock_guard lock(mutex_);
      callback = callback_;
    }
    if (!callback) return;
    try {
      (*callback)();
    } catch (const std::exception& e) {
      // Nothing above this thread can handle it: report and keep the middleware running.
      std::fprintf(stderr, "tandem bus (fastdds): data callback threw: %s\n", e.what());
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    matched_.store(s.current_count);
  }
  void on_requested_deadline_missed(dds::DataReader*,
                                    const dds::RequestedDeadlineMissedStatus& s) override {
    deadline_missed_.fetch_add(std::max<uint32_t>(1, s.total_count_change));
  }
  void on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& s) override {
    alive_.store(s.alive_count);
    if (s.not_alive_count_change > 0) liveliness_changes_.fetch_add(s.not_alive_count_change);
  }
  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& s) override {
    samples_lost_.fetch_add(std::max<int32_t>(1, s.total_count_change));
  }

  void set_callback(std::function<void()> callback) {
    std::lock_guard lock(mutex_);
    callback_ = std::make_shared<const std::function<void()>>(std::move(callback));
  }

  static dds::StatusMask mask() {
    return dds::StatusMask::data_available() << dds::StatusMask::subscription_matched()
           << dds::StatusMask::requested_deadline_missed() << dds::StatusMask::liveliness_changed()
           << dds::StatusMask::sample_lost();
  }

  std::atomic<int> matched_{0};
  std::atomic<int> alive_{0};
  std::atomic<uint64_t> deadline_missed_{0};
  std::atomic<uint64_t> liveliness_changes_{0};
  std::atomic<uint64_t> samples_lost_{0};

 private:
  std::mutex mutex_;
  std::shared_ptr<const std::function<void()>> callback_;
};

class FastReader final : public RawReader {
 public:
  FastReader(std::shared_ptr<ParticipantState> state, const std::string& topic,
             const std::string& type_name, const Qos& qos)
      : state_(std::move(state)), topic_name_(topic) {
    check_qos(qos, topic);
    auto entry = state_->topic(topic, type_name);
    type_ = entry.type;
    dds::DataReaderQos rq;  // vendor defaults, not whatever an XML default profile says
    apply_common(rq, qos);
    sample_ = type_->create_sample();
    reader_ = state_->subscriber->create_datareader(entry.topic, rq, &listener_, ReaderListener::mask());
    if (!reader_) {
      type_->delete_sample(sample_);
      throw BusError("Fast DDS could not create a reader on topic '" + topic + "' (type " +
                     type_name + "): see the Fast DDS log for the QoS it rejected" + state_->security_hint);
    }
  }

  ~FastReader() override {
    reader_->set_listener(nullptr);
    state_->subscriber->delete_datareader(reader_);
    type_->delete_sample(sample_);
  }

  bool take(void* sample, SampleInfo* info) override {
    std::lock_guard lock(mutex_);
    dds::SampleInfo fast_info;
    while (reader_->take_next_sample(sample_, &fast_info) == ReturnCode_t::RETCODE_OK) {
      // Disposals and unregistrations carry no data.
      if (!fast_info.valid_data) continue;
      type_->from_fast(sample_, sample);
      if (info) {
        info->source_timestamp_ns = fast_info.source_timestamp.to_ns();
        info->reception_ns = realtime_ns();
      }
      return true;
    }
    return false;
  }

  bool take_serialized(std::vector<std::uint8_t>& bytes, SampleInfo* info) override {
    std::lock_guard lock(mutex_);
    dds::SampleInfo fast_info;
    const fastdds_detail::CapturingType::CaptureScope capture(bytes);
    while (reader_->take_next_sample(sample_, &fast_info) == ReturnCode_t::RETCODE_OK) {
      if (!fast_info.valid_data) continue;
      if (info) {
        info->source_timestamp_ns = fast_info.source_timestamp.to_ns();
        info->reception_ns = realtime_ns();
      }
      return true;
    }
    return false;
  }

  bool wait(Duration timeout) override {
    return reader_->wait_for_unread_message(to_finite_duration(timeout));
  }

  void set_on_data(std::function<void()> callback) override {
    if (has_callback_) throw BusError("topic '" + topic_name_ + "': set_on_data called twice: expected at most once");
    has_callback_ = true;
    listener_.set_callback(std::move(callback));
  }

  ReaderStatus status() const override {
    ReaderStatus s;
    dds::SubscriptionMatchedStatus matched;
    s.matched_writers = reader_->get_subscription_matched_status(matched) == ReturnCode_t::RETCODE_OK
                            ? matched.current_count
                            : listener_.matched_.load();
    s.alive_writers = listener_.alive_.load();
    s.deadline_missed = listener_.deadline_missed_.load();
    s.liveliness_changes = listener_.liveliness_changes_.load();
    s.samples_lost = listener_.samples_lost_.load();
    return s;
  }

  bool wait_for_writers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_writers; }, count, timeout);
  }

 private:
  std::shared_ptr<ParticipantState> state_;
  std::string topic_name_;
  bool has_callback_ = false;
  const TypeEntry* type_ = nullptr;
  ReaderListener listener_;
  dds::DataReader* reader_ = nullptr;
  std::mutex mutex_;
  void* sample_ = nullptr;  // reused for every take, guarded by mutex_
};

}  // namespace

std::unique_ptr<RawReader> make_reader(std::shared_ptr<ParticipantState> state, const std::string& topic,
                                       const std::string& type_name, const Qos& qos) {
  return std::make_unique<FastReader>(std::move(state), topic, type_name, qos);
}

}  // namespace tandem::bus::fastdds
