#include "nerf/cameras/camera_path.h"

#include <gtest/gtest.h>

#include <random>

#include "nerf/cameras/path_choice.h"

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

// A hand-held walk round the origin from `from` to `to` radians (counter-clockwise seen from +z),
// radius 2, each camera looking at the origin, its centre jittered by `jitter` and every 8th held
// out, as a 360 capture's scene setup leaves it.
PreparedScene WalkScene(double from, double to, int n, double jitter, unsigned seed = 3) {
  PreparedScene scene;
  scene.kind = SceneKind::k360;
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, jitter);
  for (int i = 0; i < n; ++i) {
    const double theta = from + (to - from) * i / (n - 1);
    const Eigen::Vector3d centre(2 * std::cos(theta) + noise(random), 2 * std::sin(theta) + noise(random),
                                 0.3 + noise(random));
    PreparedView view;
    view.split = i % 8 == 0 ? Split::kTest : Split::kTrain;
    view.world_from_cam = ViewMatrix(centre, Eigen::Vector3d::UnitZ(), centre);
    scene.views.push_back(view);
  }
  return scene;
}

double Bearing(const Eigen::Matrix4d& pose) { return std::atan2(pose(1, 3), pose(0, 3)); }

// Along a half circle walked by hand, the capture path stays on the walk: every frame within the
// arc, close to the cameras on average (the rule issue 57 gives: at most the median spacing between
// neighbouring cameras), from the first training camera's place to the last's, looking at the
// subject as they did, and without the jitter's zigzag.
TEST(CameraPath, CapturePathFollowsTheWalk) {
  const PreparedScene scene = WalkScene(-1.4, -1.4 + M_PI, 126, 0.01);
  const std::vector<Eigen::Matrix4d> cameras = TrainingCameraPoses(scene);
  ASSERT_EQ(cameras.size(), 126u - 16u);
  const std::vector<Eigen::Matrix4d> path = CapturePath(scene, 120);
  ASSERT_EQ(path.size(), 120u);
  const double spacing = NeighbourSpacing(cameras);
  EXPECT_NEAR(spacing, 2 * M_PI / 125, 0.01);
  double mean = 0;
  for (double d : DistancesToNearestCamera(path, cameras)) mean += d / path.size();
  EXPECT_LT(mean, spacing);
  for (const Eigen::Matrix4d& pose : path) {
    const Eigen::Matrix3d r = pose.block<3, 3>(0, 0);
    EXPECT_TRUE((r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-9));
    EXPECT_GT(Bearing(pose), Bearing(cameras.front()) - 0.02);
    EXPECT_LT(Bearing(pose), Bearing(cameras.back()) + 0.02);
    const Eigen::Vector3d to_subject = -pose.block<3, 1>(0, 3).normalized();
    EXPECT_GT(to_subject.dot(-pose.block<3, 1>(0, 2)), std::cos(2 * M_PI / 180));  // looks at the origin
  }
  EXPECT_LT((path.front().block<3, 1>(0, 3) - cameras.front().block<3, 1>(0, 3)).norm(), 0.05);
  EXPECT_LT((path.back().block<3, 1>(0, 3) - cameras.back().block<3, 1>(0, 3)).norm(), 0.05);
  // Smooth: the bearing rises at every frame, in steps that vary little.
  for (size_t i = 1; i < path.size(); ++i) {
    const double step = Bearing(path[i]) - Bearing(path[i - 1]);
    EXPECT_GT(step, 0.3 * M_PI / 119) << i;
    EXPECT_LT(step, 2.0 * M_PI / 119) << i;
  }
}

// Where the cameras bunch (half of them in the first tenth of the walk), the path slows down
// without stopping; where a video held still (ten photos from one place), it does not stall.
TEST(CameraPath, CapturePathSlowsWhereCamerasBunch) {
  PreparedScene scene;
  for (int i = 0; i < 100; ++i) {
    const double x = i < 50 ? 0.1 * i / 50 : (i < 60 ? 0.1 : 0.1 + 0.9 * (i - 59) / 40.0);
    PreparedView view;
    view.world_from_cam = ViewMatrix(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(), Eigen::Vector3d(x, 0, 0));
    scene.views.push_back(view);
  }
  const std::vector<Eigen::Matrix4d> path = CapturePath(scene, 100);
  const auto step = [&](size_t i) { return path[i + 1](0, 3) - path[i](0, 3); };
  int in_bunch = 0, still = 0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    EXPECT_GE(step(i), -1e-9) << i;
    in_bunch += path[i](0, 3) < 0.09;
    still += std::abs(step(i)) < 1e-6;
  }
  // By length alone the first tenth would get 10 frames, by camera count 50.
  EXPECT_GT(in_bunch, 15);
  EXPECT_LT(in_bunch, 45);
  EXPECT_LE(still, 1);
}

// auto keeps the orbit for a walk all the way round, and takes the capture path where the orbit
// would cross what nobody photographed: half a circle, or three quarters with the rest a gap.
TEST(PathChoice, OrbitOnlyWhereItStaysNearTheCameras) {
  const PathChoice full = ChooseAutoPath(WalkScene(0, 2 * M_PI * 120 / 121, 121, 0.005), 120);
  EXPECT_EQ(full.name, "orbit") << full.reason;
  const PathChoice half = ChooseAutoPath(WalkScene(0, M_PI, 126, 0.005), 120);
  EXPECT_EQ(half.name, "capture");
  EXPECT_NE(half.reason.find("would leave the captured region: the photos leave a 180-degree turn"), std::string::npos)
      << half.reason;
  EXPECT_NEAR(WidestUnphotographedTurn(WalkScene(0, M_PI, 126, 0.0)), 180, 1e-6);
  EXPECT_EQ(ChooseAutoPath(WalkScene(0, 1.5 * M_PI, 180, 0.005), 120).name, "capture");
  PreparedScene fern_like;
  fern_like.kind = SceneKind::kForwardFacing;
  EXPECT_EQ(ChooseAutoPath(fern_like, 120).name, "spiral");
  PreparedScene synthetic;
  synthetic.kind = SceneKind::kSynthetic;
  EXPECT_EQ(ChooseAutoPath(synthetic, 120).name, "circle");
}

}  // namespace
}  // namespace nerf
