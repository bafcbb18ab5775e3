// The derived channels for Foxglove's 3D panel -- live from the bridge (`tandem monitor
// foxglove`) and in MCAP recordings -- built from Tandem's samples (no DDS, no clock here): frame transforms (world -> payload -> uav<i>) and a SceneUpdate with the beam,
// each quadrotor at its attachment point, the measured human force as an arrow at the grip
// and the reference path. JSON-encoded Foxglove schemas (foxglove.FrameTransforms,
// foxglove.SceneUpdate); docs/monitoring.md, "A 3D scene".
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tandem/control/params.hpp"
#include "tandem/msg/messages.hpp"

namespace tandem::scene {

using Json = nlohmann::ordered_json;

/// What the scene draws of the vehicle (config/default.yaml's plant keys).
struct Geometry {
  double payload_length_m = 2.2;
  double arm_length_m = 0.225;
  std::vector<std::array<double, 3>> attachment_points_m;
};
Geometry geometry_of(const control::VehicleParams& vehicle);

/// The reference path: a point whenever the reference moved 5 mm from the last one, the newest
/// `max_points` kept.
class ReferencePath {
 public:
  explicit ReferencePath(std::size_t max_points = 4000) : max_points_(max_points) {}
  void add(const std::array<double, 3>& position_m);
  const std::deque<std::array<double, 3>>& points() const { return points_; }

 private:
  std::size_t max_points_;
  std::deque<std::array<double, 3>> points_;
};

/// The arrow's length per newton of human force.
inline constexpr double kArrowMetresPerNewton = 0.1;

/// foxglove.FrameTransforms: world -> payload (the state's position and roll/pitch/yaw, Z-Y-X)
/// and payload -> uav<i> (attachment point i; the quadrotors are bolted to the beam).
Json frame_transforms(const msg::PlantState& state, const Geometry& geometry, int64_t stamp_ns);

/// foxglove.SceneUpdate: entity "beam" and "uav<i>" (in their own frames), "human_force" (an
/// arrow at the grip, the system's centre, along the measured force; none below 0.05 N) and
/// "reference" (the path so far and the current reference point), both in the world frame.
Json scene_update(const Geometry& geometry, const std::optional<msg::HumanWrench>& wrench,
                  const std::optional<msg::Reference>& reference, const ReferencePath& path,
                  const std::optional<msg::PlantState>& state, int64_t stamp_ns);

/// What the scene is drawn from, kept as the samples come (the bridge's and the recorder's):
/// the newest state, reference and human wrench, and the reference path. Not synchronised:
/// its owner serialises the calls.
class Tracker {
 public:
  explicit Tracker(Geometry geometry) : geometry_(std::move(geometry)) {}
  void add(const msg::PlantState& state) { state_ = state; }
  void add(const msg::Reference& reference) {
    reference_ = reference;
    path_.add(reference.position_m);
  }
  void add(const msg::HumanWrench& wrench) { wrench_ = wrench; }
  bool has_state() const { return state_.has_value(); }
  /// frame_transforms() of the newest state (call only when has_state()).
  Json transforms(int64_t stamp_ns) const;
  /// scene_update() of everything so far.
  Json update(int64_t stamp_ns) const;

 private:
  Geometry geometry_;
  std::optional<msg::PlantState> state_;
  std::optional<msg::Reference> reference_;
  std::optional<msg::HumanWrench> wrench_;
  ReferencePath path_;
};

/// The JSON Schemas of the two message types, as advertised (schemaEncoding jsonschema).
const std::string& frame_transforms_schema();
const std::string& scene_update_schema();

}  // namespace tandem::scene
