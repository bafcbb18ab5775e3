// tandem-bench-bus-pingpong: the ping-pong of tandem-bench-raw-{fastdds,cyclonedds} through
// Tandem's bus (tandem::bus::Participant, typed Writer/Reader of tandem::msg::PlantState, the
// vendor plugin chosen with --dds). The difference to the raw programs is the bus layer: the
// plugin boundary, the conversion between the project's struct and the vendor's type, and the
// callback plumbing. See pingpong.hpp for the protocol.
#include <cstdio>
#include <mutex>

#include "tandem/bench/pingpong.hpp"
#include "tandem/bus/bus.hpp"
#include "tandem/msg/messages.hpp"

int main(int argc, char** argv) {
  namespace bus = tandem::bus;
  const auto o = tandem::bench::parse_pingpong(argc, argv, true);
  try {
    const bus::Vendor vendor = bus::parse_vendor(o.dds);
    bus::ParticipantConfig config;
    config.domain_id = o.domain;
    config.name = "bench-bus-" + o.role;
    auto participant = bus::Participant::create(vendor, config);
    bus::Qos qos;   // Tandem's lockstep QoS, or its realtime one (runtime/topics.cpp)
    qos.reliability = o.best_effort ? bus::Reliability::best_effort : bus::Reliability::reliable;
    qos.history_depth = o.best_effort ? 1 : 64;
    const bool ping = o.role == "ping";
    auto writer = participant.writer<tandem::msg::PlantState>(ping ? o.ping_topic : o.pong_topic, qos);
    auto reader = participant.reader<tandem::msg::PlantState>(ping ? o.pong_topic : o.ping_topic, qos);
    tandem::bench::RoundTrips trips(o);
    std::atomic<bool> stop{false};
    tandem::msg::PlantState out;   // the listener thread's
    reader.on_sample([&](const tandem::msg::PlantState& s, const bus::SampleInfo&) {
      if (ping) {
        if (const uint64_t next = trips.on_echo(s.header.seq)) {
          out.header.seq = next;
          writer.write(out);
        }
      } else {
        if (s.header.seq == 0) stop = true;
        writer.write(s);   // the echo, unchanged
      }
    });
    if (!ping) {
      const int64_t end = tandem::bench::monotonic_ns() + static_cast<int64_t>(o.timeout_s * 1e9);
      while (!stop && tandem::bench::monotonic_ns() < end) tandem::bench::sleep_s(0.01);
      reader = {};
      return 0;
    }
    tandem::msg::PlantState first;
    std::mutex m;
    const int rc = tandem::bench::drive_ping(trips, o, [&](uint64_t seq) {
      std::lock_guard lock(m);
      first.header.seq = seq;
      writer.write(first);
    });
    // The reader goes before what its callback uses (trips, out, writer).
    reader = {};
    if (rc == 0) {
      std::printf("%s\n", trips.json("tandem bus " + std::string(bus::to_string(vendor)),
                                     o.best_effort ? "best_effort" : "reliable").c_str());
    }
    return rc;
  } catch (const bus::BusError& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 2;
  }
}
