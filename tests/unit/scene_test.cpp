#include "tandem/scene/scene.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

namespace scene = tandem::scene;
namespace msg = tandem::msg;

namespace {

scene::Geometry two_uavs() { return scene::geometry_of(tandem::control::VehicleParams{}); }

const tandem::scene::Json& entity(const tandem::scene::Json& update, const std::string& id) {
  for (const auto& e : update["entities"]) {
    if (e["id"] == id) return e;
  }
  throw std::runtime_error("no entity " + id);
}

}  // namespace

TEST(SceneTransforms, PayloadPoseAndEachUavAtItsAttachmentPoint) {
  msg::PlantState s{};
  s.position_m = {1.0, -2.0, 1.5};
  s.attitude_rad = {0.0, 0.0, std::numbers::pi / 2};   // yaw 90 deg
  const auto j = scene::frame_transforms(s, two_uavs(), 1'500'000'000);
  ASSERT_EQ(j["transforms"].size(), 3u);
  const auto& payload = j["transforms"][0];
  EXPECT_EQ(payload["parent_frame_id"], "world");
  EXPECT_EQ(payload["child_frame_id"], "payload");
  EXPECT_EQ(payload["timestamp"]["sec"], 1);
  EXPECT_EQ(payload["timestamp"]["nsec"], 500'000'000);
  EXPECT_DOUBLE_EQ(payload["translation"]["y"].get<double>(), -2.0);
  // A yaw of 90 deg: q = (0, 0, sin 45, cos 45).
  EXPECT_NEAR(payload["rotation"]["z"].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(payload["rotation"]["w"].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(j["transforms"][1]["child_frame_id"], "uav1");
  EXPECT_EQ(j["transforms"][1]["parent_frame_id"], "payload");
  EXPECT_DOUBLE_EQ(j["transforms"][1]["translation"]["y"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["transforms"][2]["translation"]["y"].get<double>(), -1.0);
}

TEST(SceneTransforms, TheRotationIsThePlantsBodyToWorld) {
  // Roll then pitch then yaw (Z-Y-X): the payload's body x axis seen in the world.
  msg::PlantState s{};
  s.attitude_rad = {0.3, -0.2, 1.1};
  const auto r = scene::frame_transforms(s, two_uavs(), 0)["transforms"][0]["rotation"];
  const Eigen::Quaterniond q(r["w"].get<double>(), r["x"].get<double>(), r["y"].get<double>(), r["z"].get<double>());
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())).toRotationMatrix();
  EXPECT_LT((q.toRotationMatrix() - expected).norm(), 1e-12);
}

TEST(SceneUpdate, BeamUavsForceArrowAndReferencePath) {
  msg::PlantState s{};
  s.position_m = {0.5, 0.0, 1.5};
  msg::HumanWrench w{};
  w.force_n = {0.0, 4.0, 0.0};
  msg::Reference r{};
  r.position_m = {0.6, 0.0, 1.5};
  scene::ReferencePath path;
  path.add({0.0, 0.0, 1.5});
  path.add({0.001, 0.0, 1.5});   // under 5 mm: not a new point
  path.add({0.6, 0.0, 1.5});
  EXPECT_EQ(path.points().size(), 2u);
  const auto update = scene::scene_update(two_uavs(), w, r, path, s, 42);
  EXPECT_EQ(update["entities"].size(), 5u);   // beam, uav1, uav2, human_force, reference
  const auto& beam = entity(update, "beam");
  EXPECT_EQ(beam["frame_id"], "payload");
  EXPECT_DOUBLE_EQ(beam["cubes"][0]["size"]["y"].get<double>(), 2.2);
  const auto& uav2 = entity(update, "uav2");
  EXPECT_EQ(uav2["frame_id"], "uav2");
  EXPECT_EQ(uav2["cylinders"].size(), 4u);
  EXPECT_DOUBLE_EQ(uav2["cylinders"][0]["pose"]["position"]["x"].get<double>(), 0.225);   // rotor 1 on +x at d
  const auto& force = entity(update, "human_force");
  ASSERT_EQ(force["arrows"].size(), 1u);
  const auto& arrow = force["arrows"][0];
  EXPECT_DOUBLE_EQ(arrow["pose"]["position"]["x"].get<double>(), 0.5);   // at the grip, the system's centre
  EXPECT_NEAR(arrow["shaft_length"].get<double>() + arrow["head_length"].get<double>(), 4.0 * scene::kArrowMetresPerNewton, 1e-12);
  // The arrow's x axis turned onto +y: a yaw of 90 deg.
  EXPECT_NEAR(arrow["pose"]["orientation"]["z"].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(force["texts"][0]["text"], "4.0 N");
  const auto& ref = entity(update, "reference");
  ASSERT_EQ(ref["lines"].size(), 1u);
  EXPECT_EQ(ref["lines"][0]["points"].size(), 2u);
  EXPECT_DOUBLE_EQ(ref["spheres"][0]["pose"]["position"]["x"].get<double>(), 0.6);
}

TEST(SceneUpdate, NoArrowWithoutAForceAndNoPathOfOnePoint) {
  msg::PlantState s{};
  msg::HumanWrench w{};
  w.force_n = {0.01, 0.0, 0.0};
  scene::ReferencePath path;
  path.add({0.0, 0.0, 0.0});
  path.add({std::nan(""), 0.0, 0.0});   // not a point
  EXPECT_EQ(path.points().size(), 1u);
  const auto update = scene::scene_update(two_uavs(), w, std::nullopt, path, s, 0);
  EXPECT_TRUE(entity(update, "human_force")["arrows"].empty());
  EXPECT_TRUE(entity(update, "reference")["lines"].empty());
  EXPECT_TRUE(entity(update, "reference")["spheres"].empty());
}

TEST(SceneSchemas, AreJsonSchemasNamedForTheirTypes) {
  const auto scene_schema = tandem::scene::Json::parse(scene::scene_update_schema());
  EXPECT_EQ(scene_schema["title"], "foxglove.SceneUpdate");
  EXPECT_EQ(scene_schema["properties"]["entities"]["items"]["properties"]["arrows"]["type"], "array");
  const auto tf_schema = tandem::scene::Json::parse(scene::frame_transforms_schema());
  EXPECT_EQ(tf_schema["title"], "foxglove.FrameTransforms");
  EXPECT_EQ(tf_schema["properties"]["transforms"]["items"]["properties"]["rotation"]["properties"].size(), 4u);
}

TEST(SceneGeometry, NUavsFromTheParameters) {
  tandem::control::VehicleParams v;
  v.attachment_points_m = {{0, 1, 0}, {0, -1, 0}, {1, 0, 0}};
  v.arm_length_m = 0.3;
  const auto g = scene::geometry_of(v);
  EXPECT_EQ(g.attachment_points_m.size(), 3u);
  msg::PlantState s{};
  EXPECT_EQ(scene::frame_transforms(s, g, 0)["transforms"].size(), 4u);
  EXPECT_EQ(scene::scene_update(g, std::nullopt, std::nullopt, scene::ReferencePath{}, s, 0)["entities"].size(), 6u);
}

TEST(SceneTracker, DrawsWhatTheFreeFunctionsDrawOfTheNewestSamples) {
  scene::Tracker tracker(two_uavs());
  EXPECT_FALSE(tracker.has_state());
  msg::PlantState old_state{}, s{};
  s.position_m = {0.5, 0.1, 1.5};
  msg::Reference r1{}, r2{};
  r1.position_m = {0.0, 0.0, 1.0};
  r2.position_m = {0.3, 0.0, 1.0};
  msg::HumanWrench w{};
  w.force_n = {2.0, 0.0, 0.0};
  tracker.add(old_state);
  tracker.add(s);
  tracker.add(r1);
  tracker.add(r2);
  tracker.add(w);
  ASSERT_TRUE(tracker.has_state());
  scene::ReferencePath path;
  path.add(r1.position_m);
  path.add(r2.position_m);
  EXPECT_EQ(tracker.transforms(7), scene::frame_transforms(s, two_uavs(), 7));
  EXPECT_EQ(tracker.update(7), scene::scene_update(two_uavs(), w, r2, path, s, 7));
}
