// tandem-recorder: subscribes to every topic of the system and writes each sample's CDR bytes as
// they came off the wire, with its receive time and source timestamp, into a recording: MCAP (.mcap) or rosbag2's
// SQLite layout (.db3), by the file's extension (docs/recording.md). In a `tandem run --record FILE` every writer and the plant wait for it,
// so that the recording starts with step 0.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <fstream>
#include <sstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "tandem/chain/flight_log.hpp"
#include "tandem/config/config.hpp"
#include "tandem/msg/idl_text.hpp"
#include "tandem/record/cdr.hpp"
#include "tandem/record/mcap.hpp"
#include "tandem/record/writer.hpp"
#include "tandem/runtime/service.hpp"
#include "tandem/scene/scene.hpp"

using namespace tandem;
namespace topics = runtime::topics;

namespace {
// Reliable topics get a deep reader history: the callback takes every sample at once, the depth
// only covers a burst while the middleware's thread is busy. Best-effort topics (realtime) keep
// the writers' QoS: a reliable reader would not match them.
bus::Qos reader_qos(const std::string& topic, runtime::Mode mode, double rate_hz) {
  bus::Qos q = runtime::qos_for(topic, mode, rate_hz);
  if (q.reliability == bus::Reliability::reliable) q.history_depth = std::max(q.history_depth, 1000);
  return q;
}

std::string qos_yaml(const bus::Qos& q) {
  return std::string("- reliability: ") + (q.reliability == bus::Reliability::reliable ? "reliable" : "best_effort") +
         "\n  durability: " + (q.durability == bus::Durability::transient_local ? "transient_local" : "volatile") +
         "\n  history: keep_last\n  depth: " + std::to_string(q.history_depth) + "\n";
}

// The handlers share the writer: the readers (owned by the context) outlive the body. `also`,
// if given, sees each sample's bytes first (the scene track).
using SampleHook = std::function<void(const std::vector<std::uint8_t>&, int64_t)>;
template <class T>
void record_topic(runtime::ServiceContext& ctx, const std::shared_ptr<record::Writer>& rec,
                  const std::string& topic, int writers, SampleHook also = {}) {
  const bus::Qos q = reader_qos(topic, ctx.mode(), ctx.params().control.rate_hz);
  const int id = rec->add_topic({topic, T::kTypeName, qos_yaml(q), record::omgidl_schema_text()});
  // The bytes as they came off the wire: nothing is decoded and encoded again.
  ctx.subscribe_serialized<T>(topic, writers, q, [rec, id, also](std::vector<std::uint8_t> bytes, const bus::SampleInfo& info) {
    const int64_t receive_ns = info.reception_ns ? info.reception_ns : runtime::wall_clock_ns();
    if (also) also(bytes, receive_ns);
    rec->add_sample(id, receive_ns, info.source_timestamp_ns, std::move(bytes));
  });
}

// The 3D scene of an MCAP recording, so that Foxglove shows it as it does live: /tf and /scene
// (tandem/scene/scene.hpp, JSON), built from the recorded state, reference and human wrench at
// every 50 ms of sim time (the bridge's 20 Hz), stamped with that state's receive time.
class SceneTrack : public std::enable_shared_from_this<SceneTrack> {
 public:
  SceneTrack(const std::shared_ptr<record::Writer>& rec, const control::Params& params)
      : rec_(rec), tracker_(scene::geometry_of(params.plant.vehicle)),
        every_(std::max<long long>(1, std::llround(0.05 / params.control.dt_s()))) {
    tf_id_ = rec->add_topic({"/tf", "foxglove.FrameTransforms", "", scene::frame_transforms_schema(), "json", "jsonschema"});
    scene_id_ = rec->add_topic({"/scene", "foxglove.SceneUpdate", "", scene::scene_update_schema(), "json", "jsonschema"});
  }
  SampleHook state() {
    // The hooks hold the track: the readers, and their callbacks, outlive the service's body.
    return [this, self = shared_from_this()](const std::vector<std::uint8_t>& bytes, int64_t t) {
      auto s = record::decode_cdr<msg::PlantState>(bytes);
      if (!s || s->header.step % every_ != 0) return;
      std::string tf, update;
      {
        std::lock_guard lock(mutex_);
        tracker_.add(*s);
        tf = tracker_.transforms(t).dump();
        update = tracker_.update(t).dump();
      }
      rec_->add_sample(tf_id_, t, t, std::vector<std::uint8_t>(tf.begin(), tf.end()));
      rec_->add_sample(scene_id_, t, t, std::vector<std::uint8_t>(update.begin(), update.end()));
    };
  }
  SampleHook reference() { return hook<msg::Reference>(); }
  SampleHook wrench() { return hook<msg::HumanWrench>(); }

 private:
  template <class T>
  SampleHook hook() {
    return [this, self = shared_from_this()](const std::vector<std::uint8_t>& bytes, int64_t) {
      if (auto sample = record::decode_cdr<T>(bytes)) {
        std::lock_guard lock(mutex_);
        tracker_.add(*sample);
      }
    };
  }
  std::shared_ptr<record::Writer> rec_;
  scene::Tracker tracker_;   // under mutex_
  long long every_;
  int tf_id_ = 0, scene_id_ = 0;
  std::mutex mutex_;
};

nlohmann::json metadata(runtime::ServiceContext& ctx) {
  const auto& p = ctx.params();
  const chain::FlightLog log(p, control::Scenario{});
  nlohmann::json idl = nlohmann::json::object();
  for (const auto& [file, text] : msg::kIdlFiles) idl[file] = text;
  nlohmann::json meta{{"recorder", ctx.name()},
          {"vendor", std::string(bus::to_string(ctx.participant().vendor()))},
          {"library", ctx.participant().library_version()},
          {"mode", runtime::to_string(ctx.mode())},
          {"dt_s", p.control.dt_s()},
          {"uav_count", p.plant.vehicle.uav_count()},
          {"rotor_speed_min_radps", p.plant.vehicle.rotor.speed_min_radps},
          {"rotor_speed_max_radps", p.plant.vehicle.rotor.speed_max_radps},
          {"trajectory_every_steps", log.log_every_steps()},
          {"trajectory_columns", log.columns()},
          // What the run flew, overrides applied: tandem-record-derive rebuilds the flight
          // record from it with the plant's own code.
          {"effective_parameters", config::settings_to_yaml({p, ctx.deployment()})},
          {"idl", idl}};
  // The run (tandem run/up set it): vendors, parameter overrides, commit; and the texts of the
  // scenario and the parameters it flew.
  if (const char* run = std::getenv("TANDEM_RUN_METADATA")) {
    const auto given = nlohmann::json::parse(run, nullptr, false);
    if (given.is_object()) meta.update(given);
  }
  for (const auto& [key, variable] : {std::pair{"scenario", "TANDEM_SCENARIO"}, std::pair{"parameters", "TANDEM_PARAMS"}}) {
    const char* path = std::getenv(variable);
    if (!path || !*path) continue;
    std::ifstream in(path);
    std::stringstream text;
    if (in && (text << in.rdbuf())) meta[key] = text.str(), meta[std::string(key) + "_file"] = path;
  }
  return meta;
}
}  // namespace

int main(int argc, char** argv) {
  runtime::ServiceMain svc("recorder", "tandem-recorder: records every topic into an MCAP file (.mcap) or a rosbag2-layout SQLite file (.db3)");
  std::string output;
  bool no_wait = false;
  double drain_s = 0.3;
  svc.cli().add_option("--output,-o", output, "the recording to write, .mcap or .db3 (replaced if it exists)")->required();
  svc.cli().add_flag("--no-wait", no_wait, "ready at once, without waiting for the chain's writers (to join a running system)");
  svc.cli().add_option("--drain-s", drain_s, "on stop, keep recording until no sample came for this long (at most 5x)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  return svc.run(argc, argv, [&](runtime::ServiceContext& ctx) {
    std::shared_ptr<record::Writer> rec = record::open_writer(output);
    const int n = ctx.params().plant.vehicle.uav_count();
    const auto w = [no_wait](int count) { return no_wait ? 0 : count; };
    // MCAP recordings carry the 3D scene too (a .db3 holds CDR topics only).
    std::shared_ptr<SceneTrack> scene_track;
    if (std::filesystem::path(output).extension() == ".mcap") scene_track = std::make_shared<SceneTrack>(rec, ctx.params());
    const auto hook = [&](SampleHook (SceneTrack::*which)()) { return scene_track ? ((*scene_track).*which)() : SampleHook{}; };
    record_topic<msg::PlantState>(ctx, rec, topics::state, w(1), hook(&SceneTrack::state));
    record_topic<msg::FtRaw>(ctx, rec, topics::ft_raw, w(1));
    record_topic<msg::HumanWrench>(ctx, rec, topics::human_wrench, w(1), hook(&SceneTrack::wrench));
    record_topic<msg::Reference>(ctx, rec, topics::reference, w(1), hook(&SceneTrack::reference));
    record_topic<msg::AttitudeSetpoint>(ctx, rec, topics::setpoint, w(1));
    record_topic<msg::WrenchCmd>(ctx, rec, topics::wrench_cmd, w(1));
    // The allocation is one topic per UAV (its slice), each recorded under its own name.
    for (int uav = 1; uav <= n; ++uav) record_topic<msg::Allocation>(ctx, rec, topics::allocation_slice(uav), w(1));
    record_topic<msg::RotorCmd>(ctx, rec, topics::rotor_cmd, w(n));
    record_topic<msg::PositionCtrlState>(ctx, rec, topics::position_ctrl_state, 0);
    record_topic<msg::Reference>(ctx, rec, topics::admittance_state, 0);   // the plant's kept copy (after a loss)
    record_topic<msg::FailsafeStatus>(ctx, rec, topics::status, 0);
    record_topic<msg::Heartbeat>(ctx, rec, topics::heartbeat, 0);
    record_topic<msg::HumanForceCmd>(ctx, rec, topics::human_force_cmd, 0);   // live pushes, if any
    if (ctx.wait_ready()) {
      ctx.set_state(runtime::ServiceState::running);
      ctx.log().info("recording to {}", output);
      // The heartbeat's detail tells a monitor how far the recording is.
      while (!ctx.wait_for_stop(std::chrono::seconds(1))) ctx.set_detail("recorded " + std::to_string(rec->samples()) + " samples");
    }
    // The last samples of a flight may still be on their way when the stop comes.
    const auto quiet_ns = static_cast<int64_t>(drain_s * 1e9);
    const int64_t give_up = runtime::wall_clock_ns() + 5 * quiet_ns;
    while (runtime::wall_clock_ns() < give_up && runtime::wall_clock_ns() - rec->last_receive_ns() < quiet_ns) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    rec->close(metadata(ctx).dump());
    ctx.log().info("recorded {} samples to {}", rec->samples(), output);
  });
}
