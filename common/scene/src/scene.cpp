#include "tandem/scene/scene.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <string>

#include "tandem/control/force_sensing.hpp"

namespace tandem::scene {

namespace {

using Vec3 = Eigen::Vector3d;

Json time_of(int64_t ns) { return {{"sec", ns / 1'000'000'000}, {"nsec", ns % 1'000'000'000}}; }
Json vec(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }
Json vec(const Vec3& v) { return vec(v.x(), v.y(), v.z()); }
Json quat(const Eigen::Quaterniond& q) { return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}; }
Json color(double r, double g, double b, double a = 1.0) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }
Json pose(const Vec3& p, const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  return {{"position", vec(p)}, {"orientation", quat(q)}};
}
Vec3 v3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

// Every primitive list present, as the schema has them.
Json entity(const std::string& id, const std::string& frame, int64_t stamp_ns) {
  return {{"timestamp", time_of(stamp_ns)}, {"frame_id", frame}, {"id", id}, {"lifetime", time_of(0)},
          {"frame_locked", true}, {"metadata", Json::array()}, {"arrows", Json::array()}, {"cubes", Json::array()},
          {"spheres", Json::array()}, {"cylinders", Json::array()}, {"lines", Json::array()},
          {"triangles", Json::array()}, {"texts", Json::array()}, {"models", Json::array()}};
}
Json cube(const Vec3& at, const Vec3& size, const Json& c) { return {{"pose", pose(at)}, {"size", vec(size)}, {"color", c}}; }
Json text(const Vec3& at, const std::string& s) {
  return {{"pose", pose(at)}, {"billboard", true}, {"font_size", 14.0}, {"scale_invariant", true},
          {"color", color(1, 1, 1)}, {"text", s}};
}

std::string fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

Geometry geometry_of(const control::VehicleParams& vehicle) {
  Geometry g;
  g.payload_length_m = vehicle.payload_length_m;
  g.arm_length_m = vehicle.arm_length_m;
  for (const auto& p : vehicle.attachment_points_m) g.attachment_points_m.push_back({p.x(), p.y(), p.z()});
  return g;
}

void ReferencePath::add(const std::array<double, 3>& p) {
  if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return;
  if (!points_.empty()) {
    const auto& last = points_.back();
    const double dx = p[0] - last[0], dy = p[1] - last[1], dz = p[2] - last[2];
    if (dx * dx + dy * dy + dz * dz < 0.005 * 0.005) return;
  }
  points_.push_back(p);
  if (points_.size() > max_points_) points_.pop_front();
}

Json frame_transforms(const msg::PlantState& state, const Geometry& geometry, int64_t stamp_ns) {
  // The plant's own rotation (roll, pitch, yaw; Z-Y-X), so the scene turns as the model does.
  const Eigen::Quaterniond attitude(control::rotation_body_to_world(v3(state.attitude_rad)));
  Json transforms = Json::array();
  transforms.push_back({{"timestamp", time_of(stamp_ns)}, {"parent_frame_id", "world"}, {"child_frame_id", "payload"},
                        {"translation", vec(v3(state.position_m))}, {"rotation", quat(attitude.normalized())}});
  for (std::size_t i = 0; i < geometry.attachment_points_m.size(); ++i) {
    transforms.push_back({{"timestamp", time_of(stamp_ns)}, {"parent_frame_id", "payload"},
                          {"child_frame_id", "uav" + std::to_string(i + 1)},
                          {"translation", vec(v3(geometry.attachment_points_m[i]))},
                          {"rotation", quat(Eigen::Quaterniond::Identity())}});
  }
  return {{"transforms", transforms}};
}

Json scene_update(const Geometry& geometry, const std::optional<msg::HumanWrench>& wrench,
                  const std::optional<msg::Reference>& reference, const ReferencePath& path,
                  const std::optional<msg::PlantState>& state, int64_t stamp_ns) {
  Json entities = Json::array();
  // The beam along body y, centred on the system's centre (the attachment points' frame).
  Json beam = entity("beam", "payload", stamp_ns);
  beam["cubes"].push_back(cube(Vec3::Zero(), {0.04, geometry.payload_length_m, 0.03}, color(0.85, 0.65, 0.3)));
  entities.push_back(beam);
  // Each quadrotor: a body, two arms, four rotor discs (rotor 1 on +x, 2 on +y, 3 on -x, 4 on -y).
  const double d = geometry.arm_length_m;
  for (std::size_t i = 0; i < geometry.attachment_points_m.size(); ++i) {
    const std::string name = "uav" + std::to_string(i + 1);
    Json uav = entity(name, name, stamp_ns);
    uav["cubes"].push_back(cube({0, 0, 0.04}, {0.12, 0.12, 0.05}, color(0.2, 0.2, 0.25)));
    uav["cubes"].push_back(cube({0, 0, 0.05}, {2 * d, 0.02, 0.01}, color(0.3, 0.3, 0.35)));
    uav["cubes"].push_back(cube({0, 0, 0.05}, {0.02, 2 * d, 0.01}, color(0.3, 0.3, 0.35)));
    const Vec3 rotors[4] = {{d, 0, 0.06}, {0, d, 0.06}, {-d, 0, 0.06}, {0, -d, 0.06}};
    for (const Vec3& r : rotors) {
      uav["cylinders"].push_back({{"pose", pose(r)}, {"size", vec(0.2, 0.2, 0.01)}, {"bottom_scale", 1.0},
                                  {"top_scale", 1.0}, {"color", color(0.3, 0.6, 0.9, 0.6)}});
    }
    uav["texts"].push_back(text({0, 0, 0.2}, name));
    entities.push_back(uav);
  }
  // The measured human force at the grip, in the world frame: the model applies the person's
  // force at the system's centre.
  Json force = entity("human_force", "world", stamp_ns);
  if (wrench && state) {
    const Vec3 f = v3(wrench->force_n);
    const double magnitude = f.norm();
    if (std::isfinite(magnitude) && magnitude >= 0.05) {
      const Eigen::Quaterniond along = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitX(), f / magnitude);
      const double length = kArrowMetresPerNewton * magnitude;
      force["arrows"].push_back({{"pose", pose(v3(state->position_m), along)}, {"shaft_length", 0.8 * length},
                                 {"shaft_diameter", 0.03}, {"head_length", 0.2 * length}, {"head_diameter", 0.07},
                                 {"color", color(0.95, 0.2, 0.2)}});
      force["texts"].push_back(text(v3(state->position_m) + f * kArrowMetresPerNewton + Vec3(0, 0, 0.1),
                                    fixed(magnitude, 1) + " N"));
    }
  }
  entities.push_back(force);
  // The reference: the path so far and where it is now.
  Json ref = entity("reference", "world", stamp_ns);
  Json points = Json::array();
  for (const auto& p : path.points()) points.push_back(vec(v3(p)));
  if (points.size() >= 2) {
    ref["lines"].push_back({{"type", 0}, {"pose", pose(Vec3::Zero())}, {"thickness", 2.0}, {"scale_invariant", true},
                            {"points", points}, {"color", color(0.3, 0.9, 0.4)}, {"colors", Json::array()},
                            {"indices", Json::array()}});
  }
  if (reference) {
    ref["spheres"].push_back({{"pose", pose(v3(reference->position_m))}, {"size", vec(0.06, 0.06, 0.06)},
                              {"color", color(0.3, 0.9, 0.4)}});
  }
  entities.push_back(ref);
  return {{"deletions", Json::array()}, {"entities", entities}};
}

Json Tracker::transforms(int64_t stamp_ns) const { return frame_transforms(*state_, geometry_, stamp_ns); }

Json Tracker::update(int64_t stamp_ns) const {
  return scene_update(geometry_, wrench_, reference_, path_, state_, stamp_ns);
}

namespace {

Json number() { return {{"type", "number"}}; }
Json string_type() { return {{"type", "string"}}; }
Json boolean() { return {{"type", "boolean"}}; }
Json object(std::initializer_list<std::pair<const char*, Json>> properties) {
  Json p = Json::object();
  for (const auto& [name, schema] : properties) p[name] = schema;
  return {{"type", "object"}, {"properties", p}};
}
Json array_of(const Json& items) { return {{"type", "array"}, {"items", items}}; }
Json time_schema() { return object({{"sec", {{"type", "integer"}, {"minimum", 0}}}, {"nsec", {{"type", "integer"}, {"minimum", 0}}}}); }
Json vector3() { return object({{"x", number()}, {"y", number()}, {"z", number()}}); }
Json quaternion() { return object({{"x", number()}, {"y", number()}, {"z", number()}, {"w", number()}}); }
Json color_schema() { return object({{"r", number()}, {"g", number()}, {"b", number()}, {"a", number()}}); }
Json pose_schema() { return object({{"position", vector3()}, {"orientation", quaternion()}}); }

std::string titled(Json schema, const std::string& title) {
  schema["title"] = title;
  schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  return schema.dump();
}

}  // namespace

const std::string& frame_transforms_schema() {
  static const std::string schema = titled(
      object({{"transforms", array_of(object({{"timestamp", time_schema()}, {"parent_frame_id", string_type()},
                                              {"child_frame_id", string_type()}, {"translation", vector3()},
                                              {"rotation", quaternion()}}))}}),
      "foxglove.FrameTransforms");
  return schema;
}

const std::string& scene_update_schema() {
  static const std::string schema = [] {
    const Json arrow = object({{"pose", pose_schema()}, {"shaft_length", number()}, {"shaft_diameter", number()},
                               {"head_length", number()}, {"head_diameter", number()}, {"color", color_schema()}});
    const Json cube_or_sphere = object({{"pose", pose_schema()}, {"size", vector3()}, {"color", color_schema()}});
    const Json cylinder = object({{"pose", pose_schema()}, {"size", vector3()}, {"bottom_scale", number()},
                                  {"top_scale", number()}, {"color", color_schema()}});
    const Json line = object({{"type", {{"type", "integer"}, {"enum", {0, 1, 2}}}}, {"pose", pose_schema()},
                              {"thickness", number()}, {"scale_invariant", boolean()}, {"points", array_of(vector3())},
                              {"color", color_schema()}, {"colors", array_of(color_schema())},
                              {"indices", array_of({{"type", "integer"}, {"minimum", 0}})}});
    const Json text_schema = object({{"pose", pose_schema()}, {"billboard", boolean()}, {"font_size", number()},
                                     {"scale_invariant", boolean()}, {"color", color_schema()}, {"text", string_type()}});
    const Json entity_schema = object(
        {{"timestamp", time_schema()}, {"frame_id", string_type()}, {"id", string_type()}, {"lifetime", time_schema()},
         {"frame_locked", boolean()},
         {"metadata", array_of(object({{"key", string_type()}, {"value", string_type()}}))},
         {"arrows", array_of(arrow)}, {"cubes", array_of(cube_or_sphere)}, {"spheres", array_of(cube_or_sphere)},
         {"cylinders", array_of(cylinder)}, {"lines", array_of(line)}, {"triangles", array_of(Json::object())},
         {"texts", array_of(text_schema)}, {"models", array_of(Json::object())}});
    return titled(object({{"deletions", array_of(object({{"timestamp", time_schema()},
                                                         {"type", {{"type", "integer"}, {"enum", {0, 1}}}},
                                                         {"id", string_type()}}))},
                          {"entities", array_of(entity_schema)}}),
                  "foxglove.SceneUpdate");
  }();
  return schema;
}

}  // namespace tandem::scene
