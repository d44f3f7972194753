#include "nerf/cameras/camera_path.h"

#include <gtest/gtest.h>

#include "datasets/blender_loader.h"
#include "datasets/llff_loader.h"
#include "util/test_util.h"

namespace nerf {
namespace {

TEST(CameraPath, SpiralLooksAtTheFocusDepthOfTheAveragePose) {
  LlffOptions options;
  options.load_images = false;
  const PreparedScene scene = PrepareScene(LoadLlffScene(EmbeddedDataDir() + "/fern", options), {});
  const std::vector<Eigen::Matrix4d> path = SpiralPath(scene, 120);
  ASSERT_EQ(path.size(), 120u);
  const double focal = 1.0 / (0.25 / (0.9 * scene.min_bound) + 0.75 / (5.0 * scene.max_bound));
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  const Eigen::Vector3d target = (AveragePose(poses) * Eigen::Vector4d(0, 0, -focal, 1)).head<3>();
  for (const Eigen::Matrix4d& pose : path) {
    const Eigen::Matrix3d r = pose.block<3, 3>(0, 0);
    EXPECT_TRUE((r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
    const Eigen::Vector3d to_target = (target - pose.block<3, 1>(0, 3)).normalized();
    EXPECT_NEAR(to_target.dot(-pose.block<3, 1>(0, 2)), 1.0, 1e-12);  // looks down -z at the target
  }
  // Two rotations: frame 60 returns to frame 0's x-y offset.
  EXPECT_NEAR(path[0](0, 3), path[60](0, 3), 1e-9);
}

TEST(CameraPath, CircleOrbitsTheFocusAtTheCamerasDistance) {
  BlenderOptions options;
  options.load_images = false;
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", options), {});
  const Eigen::Vector3d focus = FocusPoint(scene);
  EXPECT_LT(focus.norm(), 0.2);  // the lego cameras look at the origin
  const std::vector<Eigen::Matrix4d> path = CirclePath(scene, 16);
  const double distance = (path[0].block<3, 1>(0, 3) - focus).norm();
  // Cameras sit on a sphere of radius 4.03 at varied heights; the circle at their mean height and
  // mean horizontal radius lies just inside it.
  EXPECT_GT(distance, 3.5);
  EXPECT_LT(distance, 4.04);
  for (const Eigen::Matrix4d& pose : path) {
    EXPECT_NEAR((pose.block<3, 1>(0, 3) - focus).norm(), distance, 1e-9);
    EXPECT_NEAR((focus - pose.block<3, 1>(0, 3)).normalized().dot(-pose.block<3, 1>(0, 2)), 1.0, 1e-12);
  }
}

// Cameras walking round an ellipse (semi-axes 2 and 1, turned 30 degrees) at two heights, looking
// at the origin: the orbit is that ellipse at their mean height, looks at the origin, stays
// upright (no roll), starts at the first camera and goes round the same way.
TEST(CameraPath, OrbitFollowsTheEllipseOfTheCameras) {
  PreparedScene scene;
  const double turn = M_PI / 6;
  const int n = 40;
  for (int i = 0; i < n; ++i) {
    const double theta = 0.3 + 2 * M_PI * i / n;  // counter-clockwise seen from +z
    const Eigen::Vector2d local(2 * std::cos(theta), std::sin(theta));
    const Eigen::Vector2d flat = Eigen::Rotation2Dd(turn) * local;
    const Eigen::Vector3d centre(flat.x(), flat.y(), i % 2 ? 0.3 : 0.1);
    PreparedView view;
    view.world_from_cam = ViewMatrix(centre, Eigen::Vector3d::UnitZ(), centre);  // looks at the origin
    scene.views.push_back(view);
  }
  const std::vector<Eigen::Matrix4d> path = OrbitPath(scene, 90);
  ASSERT_EQ(path.size(), 90u);
  const Eigen::Vector3d focus = FocusPoint(scene);
  EXPECT_LT(focus.head<2>().norm(), 1e-6);
  for (const Eigen::Matrix4d& pose : path) {
    const Eigen::Vector3d c = pose.block<3, 1>(0, 3);
    EXPECT_NEAR(c.z(), 0.2, 1e-9);  // mean height
    const Eigen::Vector2d local = Eigen::Rotation2Dd(-turn) * Eigen::Vector2d(c.x(), c.y());
    EXPECT_NEAR(std::pow(local.x() / 2, 2) + std::pow(local.y(), 2), 1.0, 1e-6);  // on the ellipse
    EXPECT_NEAR((focus - c).normalized().dot(-pose.block<3, 1>(0, 2)), 1.0, 1e-12);  // looks at the focus
    EXPECT_NEAR(pose(2, 0), 0.0, 1e-12);  // camera x horizontal: no roll
    EXPECT_GT(pose(2, 1), 0.0);  // upright
  }
  // Starts at the first camera's bearing and turns counter-clockwise like the cameras.
  const Eigen::Vector3d first = scene.views[0].world_from_cam.block<3, 1>(0, 3);
  EXPECT_NEAR(std::atan2(path[0](1, 3), path[0](0, 3)), std::atan2(first.y(), first.x()), 1e-6);
  const double cross = path[0](0, 3) * path[1](1, 3) - path[0](1, 3) * path[1](0, 3);
  EXPECT_GT(cross, 0.0);
}

}  // namespace
}  // namespace nerf
