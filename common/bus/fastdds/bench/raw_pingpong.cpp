// tandem-bench-raw-fastdds: the ping-pong of tandem-bench-bus-pingpong written directly on
// Fast DDS 2.9's DDS API, the baseline the bus is measured against (tandem bench). Same message
// (fastddsgen's tandem::PlantState from the project's IDL), the same QoS the backend sets
// (backend.cpp apply_common, synchronous publication, no data sharing), the same loopback-only
// profile (deploy/fast/localhost.xml through profiles.cpp); listener callbacks, as the backend.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <cstdio>

#include "plant.h"
#include "plantPubSubTypes.h"
#include "profiles.hpp"
#include "tandem/bench/pingpong.hpp"

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

// As backend.cpp's apply_common for the two QoS the bench uses.
template <class EntityQos>
void tandem_qos(EntityQos& q, bool best_effort) {
  const int depth = best_effort ? 1 : 64;
  q.reliability().kind = best_effort ? fdds::BEST_EFFORT_RELIABILITY_QOS : fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.resource_limits().max_instances = 256;
  q.resource_limits().max_samples_per_instance = depth;
  q.resource_limits().max_samples = 256 * depth;
  q.resource_limits().allocated_samples = std::min(100, 256 * depth);
  q.data_sharing().off();
}

class Listener final : public fdds::DataReaderListener {
 public:
  Listener(bool ping, tandem::bench::RoundTrips* trips) : ping_(ping), trips_(trips) {}
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (ping_) {
        if (const uint64_t next = trips_->on_echo(sample_.header_().seq())) write(next);
      } else {
        if (sample_.header_().seq() == 0) stop = true;
        writer->write(&sample_);   // the echo, unchanged
      }
    }
  }
  void write(uint64_t seq) {
    sample_.header_().seq(seq);
    writer->write(&sample_);
  }
  fdds::DataWriter* writer = nullptr;
  std::atomic<bool> stop{false};

 private:
  bool ping_;
  tandem::bench::RoundTrips* trips_;
  tandem::PlantState sample_;   // used by the listener thread only
};

}  // namespace

int main(int argc, char** argv) {
  const auto o = tandem::bench::parse_pingpong(argc, argv, false);
  // As the backend: no intra-process shortcut.
  auto settings = eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);

  fdds::DomainParticipantQos pqos;
  try {
    tandem::bus::ParticipantConfig config;
    config.domain_id = o.domain;
    pqos = tandem::bus::fastdds::participant_qos(config);   // loopback only, checked
  } catch (const std::exception& e) {
    std::fprintf(stderr, "raw fastdds: %s\n", e.what());
    return 1;
  }
  pqos.name("bench-raw-" + o.role);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* pp = factory->create_participant(o.domain, pqos);
  if (!pp) {
    std::fprintf(stderr, "raw fastdds: cannot create a participant on domain %d\n", o.domain);
    return 1;
  }
  fdds::TypeSupport type(new tandem::PlantStatePubSubType());
  type->auto_fill_type_information(false);
  type->auto_fill_type_object(false);
  type.register_type(pp);
  fdds::Topic* ping_topic = pp->create_topic(o.ping_topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* pong_topic = pp->create_topic(o.pong_topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* pub = pp->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* sub = pp->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);

  const bool ping = o.role == "ping";
  tandem::bench::RoundTrips trips(o);
  Listener listener(ping, &trips);
  fdds::DataWriterQos wq;
  tandem_qos(wq, o.best_effort);
  wq.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  listener.writer = pub->create_datawriter(ping ? ping_topic : pong_topic, wq, nullptr, fdds::StatusMask::none());
  fdds::DataReaderQos rq;
  tandem_qos(rq, o.best_effort);
  fdds::DataReader* reader =
      sub->create_datareader(ping ? pong_topic : ping_topic, rq, &listener, fdds::StatusMask::data_available());
  if (!listener.writer || !reader) {
    std::fprintf(stderr, "raw fastdds: cannot create the writer or the reader\n");
    return 1;
  }
  int rc = 0;
  if (ping) {
    tandem::PlantState sample;
    std::mutex m;   // the main thread's writes only
    rc = tandem::bench::drive_ping(trips, o, [&](uint64_t seq) {
      std::lock_guard lock(m);
      sample.header_().seq(seq);
      listener.writer->write(&sample);
    });
    if (rc == 0) std::printf("%s\n", trips.json("raw fastdds", o.best_effort ? "best_effort" : "reliable").c_str());
  } else {
    const int64_t end = tandem::bench::monotonic_ns() + static_cast<int64_t>(o.timeout_s * 1e9);
    while (!listener.stop && tandem::bench::monotonic_ns() < end) tandem::bench::sleep_s(0.01);
  }
  reader->set_listener(nullptr);
  pp->delete_contained_entities();
  factory->delete_participant(pp);
  return rc;
}
