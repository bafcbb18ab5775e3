// A Fast DDS DataWriter behind RawWriter: the sample converted into fastddsgen's type, written
// synchronously.
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>

#include "fast_backend.hpp"
#include "tandem/bus/wait.hpp"

namespace tandem::bus::fastdds {

namespace {

class FastWriter final : public RawWriter {
 public:
  FastWriter(std::shared_ptr<ParticipantState> state, const std::string& topic,
             const std::string& type_name, const Qos& qos)
      : state_(std::move(state)), topic_name_(topic) {
    check_qos(qos, topic);
    auto entry = state_->topic(topic, type_name);
    type_ = entry.type;
    dds::DataWriterQos wq;  // vendor defaults, not whatever an XML default profile says
    apply_common(wq, qos);
    if (qos.liveliness_lease > Duration::zero()) {
      // An AUTOMATIC writer asserts liveliness at this period; a third of the lease leaves
      // room for two lost assertions.
      wq.liveliness().announcement_period = to_finite_duration(qos.liveliness_lease / 3);
    }
    wq.ownership_strength().value = static_cast<uint32_t>(std::max<int32_t>(0, qos.ownership_strength));
    // Synchronous: the sample is sent from write() itself, no hand-off to a sender thread.
    wq.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
    sample_ = type_->create_sample();
    writer_ = state_->publisher->create_datawriter(entry.topic, wq, nullptr, dds::StatusMask::none());
    if (!writer_) {
      type_->delete_sample(sample_);
      throw BusError("Fast DDS could not create a writer on topic '" + topic + "' (type " +
                     type_name + "): see the Fast DDS log for the QoS it rejected" + state_->security_hint);
    }
  }

  ~FastWriter() override {
    state_->publisher->delete_datawriter(writer_);
    type_->delete_sample(sample_);
  }

  void write(const void* sample) override {
    std::lock_guard lock(mutex_);
    type_->to_fast(sample, sample_);
    if (!writer_->write(sample_)) {
      throw BusError("Fast DDS failed to write a sample on topic '" + topic_name_ + "' (type " +
                     type_->name + "): expected the writer's history to accept it");
    }
  }

  WriterStatus status() const override {
    WriterStatus s;
    dds::PublicationMatchedStatus matched;
    if (writer_->get_publication_matched_status(matched) == ReturnCode_t::RETCODE_OK) {
      s.matched_readers = matched.current_count;
    }
    dds::OfferedDeadlineMissedStatus deadline;
    if (writer_->get_offered_deadline_missed_status(deadline) == ReturnCode_t::RETCODE_OK) {
      s.deadline_missed = deadline.total_count;
    }
    return s;
  }

  bool wait_for_readers(int count, Duration timeout) override {
    return wait_for_matched([this] { return status().matched_readers; }, count, timeout);
  }

  void set_ownership_strength(int32_t strength) override {
    // Not under mutex_: set_qos sends a discovery update, and a write() waiting for mutex_ on
    // a middleware thread must not hold that up. The DataWriter synchronises itself.
    dds::DataWriterQos wq = writer_->get_qos();
    wq.ownership_strength().value = static_cast<uint32_t>(std::max<int32_t>(0, strength));
    if (writer_->set_qos(wq) != ReturnCode_t::RETCODE_OK) {
      throw BusError("Fast DDS refused ownership strength " + std::to_string(strength) + " for the writer on topic '" +
                     topic_name_ + "': expected a changeable OWNERSHIP_STRENGTH");
    }
  }

 private:
  std::shared_ptr<ParticipantState> state_;
  std::string topic_name_;
  const TypeEntry* type_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  std::mutex mutex_;
  void* sample_ = nullptr;  // reused for every write, guarded by mutex_
};

}  // namespace

std::unique_ptr<RawWriter> make_writer(std::shared_ptr<ParticipantState> state, const std::string& topic,
                                       const std::string& type_name, const Qos& qos) {
  return std::make_unique<FastWriter>(std::move(state), topic, type_name, qos);
}

}  // namespace tandem::bus::fastdds
