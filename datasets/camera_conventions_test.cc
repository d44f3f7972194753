#include "datasets/camera_conventions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "util/atomic_file.h"

namespace nerf {
namespace {

Eigen::Matrix4d SomeWorldFromCam() {
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 3>(0, 0) =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  world_from_cam.block<3, 1>(0, 3) << 0.25, -1.5, 3.0;
  return world_from_cam;
}

TEST(CameraConventions, LlffRoundTripIsExact) {
  const Eigen::Matrix4d world_from_cam = SomeWorldFromCam();
  const Matrix35d llff = LlffFromWorldFromCam(world_from_cam, 3024, 4032, 3260.5);
  EXPECT_EQ(WorldFromCamFromLlff(llff), world_from_cam);
  EXPECT_EQ(llff.col(4), Eigen::Vector3d(3024, 4032, 3260.5));
  EXPECT_EQ(LlffFromWorldFromCam(WorldFromCamFromLlff(llff), 3024, 4032, 3260.5), llff);
}

TEST(CameraConventions, LlffColumnsMeanDownRightBackwards) {
  const Eigen::Matrix4d world_from_cam = SomeWorldFromCam();
  const Matrix35d llff = LlffFromWorldFromCam(world_from_cam, 1, 1, 1);
  // Our camera y is up, so LLFF's "down" column is its negation; x is right; z is backwards.
  EXPECT_EQ(llff.col(0), (-world_from_cam.block<3, 1>(0, 1)).eval());
  EXPECT_EQ(llff.col(1), (world_from_cam.block<3, 1>(0, 0)).eval());
  EXPECT_EQ(llff.col(2), (world_from_cam.block<3, 1>(0, 2)).eval());
}

// Blender's camera-to-world matrices in OpenGL axes are ours unchanged: every lego camera sits on a
// sphere around the origin and looks at it along its -z axis, upright (its y axis has a positive
// world-z component, Blender's up), and the conversion round-trips.
TEST(CameraConventions, OpenGlIsOurs) {
  const nlohmann::json root =
      nlohmann::json::parse(ReadFileToString(std::string(NERF_DATASETS_DIR) + "/lego_small/transforms_train.json"));
  ASSERT_GE(root["frames"].size(), 10u);
  for (const nlohmann::json& frame : root["frames"]) {
    Eigen::Matrix4d transform;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) transform(r, c) = frame["transform_matrix"][r][c].get<double>();
    }
    const Eigen::Matrix4d world_from_cam = WorldFromCamFromOpenGl(transform);
    const Eigen::Vector3d centre = world_from_cam.block<3, 1>(0, 3);
    const Eigen::Vector3d forward = -world_from_cam.block<3, 1>(0, 2);
    EXPECT_GT(forward.dot(-centre.normalized()), std::cos(2.0 * M_PI / 180)) << frame["file_path"];
    EXPECT_GT(world_from_cam(2, 1), 0.0) << frame["file_path"];
    EXPECT_EQ(OpenGlFromWorldFromCam(world_from_cam), transform);
  }
}

TEST(CameraConventions, ColmapRoundTripAndAxes) {
  const Eigen::Matrix4d world_from_cam = SomeWorldFromCam();
  Eigen::Quaterniond rotation;
  Eigen::Vector3d translation;
  ColmapFromWorldFromCam(world_from_cam, &rotation, &translation);
  EXPECT_TRUE(WorldFromCamFromColmap(rotation, translation).isApprox(world_from_cam, 1e-14));

  // A point 2 units in front of the camera: COLMAP puts it at z = +2, ours at z = -2; a point above
  // the image centre has COLMAP y < 0 and our y > 0.
  const Eigen::Vector3d point_in_ours(0.0, 0.5, -2.0);
  const Eigen::Vector3d point_world =
      world_from_cam.block<3, 3>(0, 0) * point_in_ours + world_from_cam.block<3, 1>(0, 3);
  const Eigen::Vector3d point_in_colmap = rotation * point_world + translation;
  EXPECT_TRUE(point_in_colmap.isApprox(Eigen::Vector3d(0.0, -0.5, 2.0), 1e-12));
}

}  // namespace
}  // namespace nerf
