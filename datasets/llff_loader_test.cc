#include "datasets/llff_loader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "datasets/npy.h"
#include "datasets/scene_loader.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

TEST(LlffLoader, ReadsTheSharedFernScene) {
  NERF_REQUIRE_SHARED_DATA();
  const std::string dir = SharedDataDir() + "/fern";
  const NpyArray raw = ReadNpy(dir + "/poses_bounds.npy");
  const LlffPosesBounds poses_bounds = ReadLlffPosesBounds(dir + "/poses_bounds.npy");
  ASSERT_EQ(poses_bounds.poses.size(), 20u);
  for (size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(poses_bounds.poses[i](0, 4), 3024.0);
    EXPECT_EQ(poses_bounds.poses[i](1, 4), 4032.0);
    EXPECT_EQ(poses_bounds.poses[i](2, 4), raw.at(i, 14));  // focal, element (2, 4) of the 3x5
    EXPECT_EQ(poses_bounds.bounds[i](0), raw.at(i, 15));
  }

  LlffOptions options;
  options.downsample = 8;
  options.load_images = false;
  const Scene scene = LoadLlffScene(dir, options);
  ASSERT_EQ(scene.views.size(), 20u);
  EXPECT_EQ(scene.ViewsInSplit(Split::kTest), (std::vector<int>{0, 8, 16}));
  EXPECT_EQ(scene.ViewsInSplit(Split::kTrain).size(), 17u);
  EXPECT_EQ(scene.kind, SceneKind::kForwardFacing);
  EXPECT_FALSE(scene.has_alpha);
  const View& view = scene.views[3];
  EXPECT_EQ(view.name, "image003.png");
  EXPECT_EQ(view.camera.width, 504);
  EXPECT_EQ(view.camera.height, 378);
  EXPECT_DOUBLE_EQ(view.camera.fx, raw.at(3, 14) / 8.0);
  EXPECT_DOUBLE_EQ(view.camera.fy, raw.at(3, 14) / 8.0);
  EXPECT_EQ(view.world_from_cam, WorldFromCamFromLlff(poses_bounds.poses[3]));
  EXPECT_GT(scene.far, scene.near);
}

TEST(LlffLoader, ReadsTheEmbeddedFernWithPixels) {
  const Scene scene = LoadScene(EmbeddedDataDir() + "/fern");
  ASSERT_EQ(scene.views.size(), 20u);
  const View& view = scene.views[0];
  EXPECT_EQ(view.name, "IMG_4026.JPG");
  EXPECT_EQ(view.image.width, 1008);
  EXPECT_EQ(view.image.height, 756);
  EXPECT_EQ(view.image.channels, 3);
  EXPECT_NEAR(view.camera.fx * 4.0, ReadLlffPosesBounds(EmbeddedDataDir() + "/fern/poses_bounds.npy").poses[0](2, 4), 1e-9);
}

// A tiny LLFF folder: `num_images` 8x6 PNGs and `num_poses` poses.
fs::path MakeTinyLlff(int num_images, int num_poses) {
  const fs::path dir = MakeTestTempDir();
  fs::create_directories(dir / "images");
  for (int i = 0; i < num_images; ++i) {
    Image image(8, 6, 3);
    WriteImage((dir / "images" / StrCat("im", i, ".png")).string(), image);
  }
  LlffPosesBounds poses_bounds;
  for (int i = 0; i < num_poses; ++i) {
    poses_bounds.poses.push_back(LlffFromWorldFromCam(Eigen::Matrix4d::Identity(), 6, 8, 10));
    poses_bounds.bounds.emplace_back(1.0, 5.0);
  }
  WriteLlffPosesBounds((dir / "poses_bounds.npy").string(), poses_bounds);
  return dir;
}

TEST(LlffLoader, ReadsWhatItWrites) {
  const fs::path dir = MakeTinyLlff(3, 3);
  const Scene scene = LoadLlffScene(dir.string());
  ASSERT_EQ(scene.views.size(), 3u);
  EXPECT_EQ(scene.views[1].world_from_cam, Eigen::Matrix4d::Identity());
  EXPECT_EQ(scene.views[1].camera.fx, 10.0);
  EXPECT_EQ(scene.near, 1.0);
  EXPECT_EQ(scene.far, 5.0);
}

TEST(LlffLoader, NamesTheProblemInBadInput) {
  EXPECT_INPUT_ERROR(LoadLlffScene("/no/such/scene"), "/no/such/scene: scene folder not found");

  const fs::path mismatch = MakeTinyLlff(3, 2);
  EXPECT_INPUT_ERROR(LoadLlffScene(mismatch.string()), "has 3 images but");

  const fs::path no_poses = MakeTinyLlff(2, 2);
  fs::remove(no_poses / "poses_bounds.npy");
  EXPECT_INPUT_ERROR(LoadLlffScene(no_poses.string()), "poses_bounds.npy: file not found");

  const fs::path truncated = MakeTinyLlff(2, 2);
  fs::resize_file(truncated / "poses_bounds.npy", fs::file_size(truncated / "poses_bounds.npy") - 9);
  EXPECT_INPUT_ERROR(LoadLlffScene(truncated.string()), "truncated .npy data");

  const fs::path corrupt = MakeTinyLlff(2, 2);
  std::ofstream(corrupt / "images" / "im1.png") << "this is not a png";
  EXPECT_INPUT_ERROR(LoadLlffScene(corrupt.string()), "im1.png: cannot read image");

  const fs::path mixed = MakeTinyLlff(2, 2);
  WriteImage((mixed / "images" / "im1.png").string(), Image(10, 6, 3));
  EXPECT_INPUT_ERROR(LoadLlffScene(mixed.string()), "all images must have one size");

  const fs::path wrong_shape = MakeTinyLlff(2, 2);
  NpyArray array;
  array.shape = {2, 15};
  array.data.assign(30, 1.0);
  WriteNpy((wrong_shape / "poses_bounds.npy").string(), array);
  EXPECT_INPUT_ERROR(LoadLlffScene(wrong_shape.string()), "expected an N x 17 array");

  LlffOptions options;
  options.downsample = 4;
  EXPECT_INPUT_ERROR(LoadLlffScene(MakeTinyLlff(2, 2).string(), options), "images_4: image folder not found");
}

TEST(SceneLoader, RejectsAFolderOfNeitherFormat) {
  EXPECT_INPUT_ERROR(DetectSceneFormat(MakeTestTempDir().string()), "not a scene folder");
}

TEST(SceneLayout, ClassifiesForwardFacingAnd360) {
  std::vector<Eigen::Matrix4d> forward, around;
  for (int i = 0; i < 8; ++i) {
    Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
    pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
    forward.push_back(pose);
    pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(2 * M_PI * i / 8, Eigen::Vector3d::UnitY()).toRotationMatrix();
    around.push_back(pose);
  }
  EXPECT_EQ(ClassifyCameraLayout(forward), SceneKind::kForwardFacing);
  EXPECT_EQ(ClassifyCameraLayout(around), SceneKind::k360);
}

}  // namespace
}  // namespace nerf
