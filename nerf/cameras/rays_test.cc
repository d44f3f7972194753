#include "nerf/cameras/rays.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "datasets/blender_loader.h"
#include "datasets/llff_loader.h"
#include "nerf/cameras/scene_setup.h"
#include "util/test_util.h"

namespace nerf {
namespace {

TEST(Rays, PinholeRaysPassThroughPixelCentres) {
  // Principal point at the centre of pixel (4, 3).
  const PinholeCamera camera{9, 7, 10.0, 10.0, 4.5, 3.5};
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 1>(0, 3) << 1, 2, 3;
  RaySpace space;
  space.near = 2;
  space.far = 6;
  const Ray<double> centre = CameraRay(camera, world_from_cam, 4, 3, space);
  EXPECT_EQ(centre.direction[2], -1.0);
  EXPECT_EQ(centre.direction[0], 0.0);
  EXPECT_EQ(centre.origin[1], 2.0);
  EXPECT_EQ(centre.direction[1], 0.0);
  // Column 0, row 0 is left (-x) and up (+y) of the centre, its centre 4 and 3 pixels away.
  const Ray<double> top_left = CameraRay(camera, world_from_cam, 0, 0, space);
  EXPECT_DOUBLE_EQ(top_left.direction[0], -0.4);
  EXPECT_DOUBLE_EQ(top_left.direction[1], 0.3);
  EXPECT_NEAR(std::hypot(top_left.viewdir[0], top_left.viewdir[1], top_left.viewdir[2]), 1.0, 1e-15);
}

TEST(Rays, NdcRaysStartOnTheNearPlaneOfForwardFacingScenes) {
  NERF_REQUIRE_SHARED_DATA();
  LlffOptions options;
  options.downsample = 8;
  options.load_images = false;
  const PreparedScene scene = PrepareScene(LoadLlffScene(SharedDataDir() + "/fern", options), {});
  ASSERT_TRUE(scene.space.ndc);
  EXPECT_NEAR(scene.min_bound, 1.0 / 0.75, 1e-12);
  for (const PreparedView& view : scene.views) {
    const Ray<double> ray = CameraRay(view.camera, view.world_from_cam, 100, 200, scene.space);
    EXPECT_NEAR(ray.origin[2], -1.0, 1e-9);
    EXPECT_NEAR(ray.origin[2] + ray.direction[2], 1.0, 1e-9);
  }
  // Recentering puts the average camera at the origin, looking down -z.
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  EXPECT_TRUE(AveragePose(poses).isApprox(Eigen::Matrix4d::Identity(), 1e-9));
}

// A ring of 24 cameras looking at (1, 2, 0.5) from radius 3, and one camera that COLMAP placed
// far away (12 units): the scale comes from the ring, not the stray camera.
TEST(SceneSetup, UnboundedScaleIgnoresAStrayCamera) {
  Scene scene;
  scene.source = "ring";
  const Eigen::Vector3d subject(1, 2, 0.5);
  for (int v = 0; v < 25; ++v) {
    const double angle = 2 * M_PI * v / 24, radius = v == 24 ? 12.0 : 3.0;
    const Eigen::Vector3d centre = subject + Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle),
                                                             v % 2 ? 0.3 : -0.3);
    const Eigen::Vector3d backwards = (centre - subject).normalized();
    const Eigen::Vector3d right = Eigen::Vector3d::UnitZ().cross(backwards).normalized();
    View view;
    view.name = "view_" + std::to_string(v);
    view.world_from_cam = Eigen::Matrix4d::Identity();
    view.world_from_cam.block<3, 1>(0, 0) = right;
    view.world_from_cam.block<3, 1>(0, 1) = backwards.cross(right);
    view.world_from_cam.block<3, 1>(0, 2) = backwards;
    view.world_from_cam.block<3, 1>(0, 3) = centre;
    view.camera = {8, 6, 8.0, 8.0, 4.0, 3.0};
    view.image = Image(8, 6, 3);
    scene.views.push_back(view);
  }
  std::vector<Eigen::Matrix4d> poses;
  for (const View& view : scene.views) poses.push_back(view.world_from_cam);
  scene.kind = ClassifyCameraLayout(poses);
  ASSERT_EQ(scene.kind, SceneKind::k360);
  scene.near = 1;
  scene.far = 20;
  const PreparedScene prepared = PrepareScene(scene, {});
  ASSERT_TRUE(prepared.space.contracted);
  double ring_farthest = 0;
  for (int v = 0; v < 24; ++v) {
    const Eigen::Vector3d centre = prepared.views[v].world_from_cam.block<3, 1>(0, 3);
    ring_farthest = std::max(ring_farthest, centre.lpNorm<Eigen::Infinity>());
  }
  EXPECT_NEAR(ring_farthest, 1.0, 1e-9);
  const Eigen::Vector3d stray = prepared.views[24].world_from_cam.block<3, 1>(0, 3);
  EXPECT_GT(stray.lpNorm<Eigen::Infinity>(), 3.0);
  bool said = false;
  for (const SetupChoice& choice : prepared.choices) {
    if (choice.name == "normalisation") said = choice.reason.find("1 camera(s) beyond twice the median") != std::string::npos;
  }
  EXPECT_TRUE(said);
}

TEST(SceneSetup, ChoosesPerSceneAndSaysWhy) {
  BlenderOptions blender;
  blender.load_images = false;
  const PreparedScene lego = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", blender), {});
  EXPECT_FALSE(lego.space.ndc);
  EXPECT_TRUE(lego.white_background);
  EXPECT_EQ(lego.space.near, 2.0);
  EXPECT_EQ(lego.space.far, 6.0);
  ASSERT_EQ(lego.choices.size(), 2u);
  EXPECT_NE(lego.choices[0].reason.find("RGBA"), std::string::npos);

  LlffOptions llff;
  llff.load_images = false;
  SceneSetupOptions options;
  options.ndc = Toggle::kOff;
  const PreparedScene fern = PrepareScene(LoadLlffScene(EmbeddedDataDir() + "/fern", llff), options);
  EXPECT_FALSE(fern.space.ndc);
  EXPECT_FALSE(fern.white_background);
  EXPECT_NEAR(fern.space.near, 0.9 / 0.75, 1e-12);
  EXPECT_EQ(fern.choices.back().reason, "set by option");
}

}  // namespace
}  // namespace nerf
