// tandem-bench-raw-cyclonedds: the ping-pong of tandem-bench-bus-pingpong written directly on
// Cyclone DDS's C API, the baseline the bus is measured against (tandem bench). Same message
// (idlc's tandem_PlantState from the project's IDL), same QoS (make_qos of the backend), same
// loopback-only configuration (deploy/cyclone/localhost.xml, embedded) as the Tandem backend;
// listener callbacks, so the data path is the one the backend uses. See pingpong.hpp.
#include <dds/dds.h>

#include <cstdio>
#include <memory>

#include "cyclone_backend.hpp"
#include "embedded_profiles.hpp"
#include "plant.h"
#include "tandem/bench/pingpong.hpp"

namespace {

namespace cy = tandem::bus::cyclonedds;

struct Endpoints {
  dds_entity_t writer = 0;
  dds_entity_t reader = 0;
  tandem::bench::RoundTrips* trips = nullptr;   // ping only
  bool ping = false;
  std::atomic<bool> stop{false};
};

void write_seq(dds_entity_t writer, tandem_PlantState& sample, uint64_t seq) {
  sample.header.seq = seq;
  if (const dds_return_t rc = dds_write(writer, &sample); rc < 0) {
    std::fprintf(stderr, "raw cyclonedds: dds_write failed: %s\n", dds_strretcode(rc));
  }
}

void on_data(dds_entity_t reader, void* arg) {
  auto* e = static_cast<Endpoints*>(arg);
  // One sample buffer per thread: Cyclone serialises listener calls of a reader.
  static thread_local tandem_PlantState sample{};
  void* samples[1] = {&sample};
  dds_sample_info_t info[1];
  while (dds_take(reader, samples, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    if (e->ping) {
      if (const uint64_t next = e->trips->on_echo(sample.header.seq)) write_seq(e->writer, sample, next);
    } else {
      if (sample.header.seq == 0) e->stop = true;
      dds_write(e->writer, &sample);   // the echo, unchanged
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const auto o = tandem::bench::parse_pingpong(argc, argv, false);
  const dds_entity_t domain = dds_create_domain(static_cast<dds_domainid_t>(o.domain), cy::kLocalhostProfileXml);
  if (domain < 0) {
    std::fprintf(stderr, "raw cyclonedds: the loopback profile was rejected: %s\n", dds_strretcode(domain));
    return 1;
  }
  const dds_entity_t pp = dds_create_participant(static_cast<dds_domainid_t>(o.domain), nullptr, nullptr);
  if (pp < 0) {
    std::fprintf(stderr, "raw cyclonedds: cannot create a participant: %s\n", dds_strretcode(pp));
    return 1;
  }
  const bool ping = o.role == "ping";
  tandem::bus::Qos qos;   // Tandem's lockstep QoS, or its realtime one (runtime/topics.cpp)
  qos.reliability = o.best_effort ? tandem::bus::Reliability::best_effort : tandem::bus::Reliability::reliable;
  qos.history_depth = o.best_effort ? 1 : 64;
  std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> wq(cy::make_qos(qos, true, "bench"), dds_delete_qos);
  std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> rq(cy::make_qos(qos, false, "bench"), dds_delete_qos);
  const dds_entity_t ping_topic = dds_create_topic(pp, &tandem_PlantState_desc, o.ping_topic.c_str(), nullptr, nullptr);
  const dds_entity_t pong_topic = dds_create_topic(pp, &tandem_PlantState_desc, o.pong_topic.c_str(), nullptr, nullptr);

  tandem::bench::RoundTrips trips(o);
  Endpoints e;
  e.ping = ping;
  e.trips = &trips;
  e.writer = dds_create_writer(pp, ping ? ping_topic : pong_topic, wq.get(), nullptr);
  dds_listener_t* listener = dds_create_listener(&e);
  dds_lset_data_available(listener, on_data);
  e.reader = dds_create_reader(pp, ping ? pong_topic : ping_topic, rq.get(), listener);
  if (e.writer < 0 || e.reader < 0) {
    std::fprintf(stderr, "raw cyclonedds: cannot create the writer or the reader\n");
    return 1;
  }
  int rc = 0;
  if (ping) {
    tandem_PlantState sample{};
    rc = tandem::bench::drive_ping(trips, o, [&](uint64_t seq) { write_seq(e.writer, sample, seq); });
    if (rc == 0) std::printf("%s\n", trips.json("raw cyclonedds", o.best_effort ? "best_effort" : "reliable").c_str());
  } else {
    const int64_t end = tandem::bench::monotonic_ns() + static_cast<int64_t>(o.timeout_s * 1e9);
    while (!e.stop && tandem::bench::monotonic_ns() < end) tandem::bench::sleep_s(0.01);
  }
  dds_delete(pp);
  dds_delete_listener(listener);
  dds_delete(domain);
  return rc;
}
