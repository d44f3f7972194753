#include "datasets/blender_loader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

TEST(BlenderLoader, ReadsTheSharedLegoScene) {
  NERF_REQUIRE_SHARED_DATA();
  BlenderOptions options;
  options.load_images = false;
  const Scene scene = LoadBlenderScene(SharedDataDir() + "/lego", options);
  EXPECT_EQ(scene.ViewsInSplit(Split::kTrain).size(), 100u);
  EXPECT_EQ(scene.ViewsInSplit(Split::kTest).size(), 25u);
  EXPECT_EQ(scene.kind, SceneKind::kSynthetic);
  EXPECT_TRUE(scene.has_alpha);
  const View& view = scene.views.front();
  EXPECT_EQ(view.camera.width, 800);
  EXPECT_NEAR(view.camera.fx, 1111.111, 1e-3);
  EXPECT_NEAR(view.camera.fx, 0.5 * 800 / std::tan(0.5 * 0.6911112070083618), 1e-9);
  EXPECT_EQ(scene.near, 2.0);
  EXPECT_EQ(scene.far, 6.0);
}

TEST(BlenderLoader, ReadsTheEmbeddedLegoWithPixels) {
  BlenderOptions options;
  const Scene scene = LoadBlenderScene(EmbeddedDataDir() + "/lego_small", options);
  EXPECT_EQ(scene.ViewsInSplit(Split::kTrain).size(), 100u);
  EXPECT_EQ(scene.ViewsInSplit(Split::kTest).size(), 25u);
  const Image& image = scene.views.front().image;
  EXPECT_EQ(image.width, 100);
  EXPECT_EQ(image.channels, 4);
  EXPECT_NEAR(scene.views.front().camera.fx, 0.125 * 1111.111, 1e-3);
  // Corners are empty background, the centre is the model.
  EXPECT_EQ(image.at(0, 0, 3), 0.0f);
  EXPECT_GT(image.at(50, 50, 3), 0.5f);

  options.half_res = true;
  options.test_skip = 5;
  const Scene half = LoadBlenderScene(EmbeddedDataDir() + "/lego_small", options);
  EXPECT_EQ(half.views.front().image.width, 50);
  EXPECT_EQ(half.ViewsInSplit(Split::kTest).size(), 5u);
}

void WriteTransforms(const fs::path& dir, const std::string& text) {
  std::ofstream(dir / "transforms_train.json") << text;
}

TEST(BlenderLoader, NamesTheProblemInBadInput) {
  const fs::path dir = MakeTestTempDir();
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "transforms_train.json: file not found");
  WriteTransforms(dir, "{ not json");
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "transforms_train.json: invalid JSON");
  WriteTransforms(dir, R"({"camera_angle_x": 0.7, "frames": []})");
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "transforms_train.json: has no frames");
  WriteTransforms(dir, R"({"frames": [{"file_path": "a"}]})");
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "missing number 'camera_angle_x'");
  const std::string identity = "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]";
  WriteTransforms(dir, R"({"camera_angle_x": 0.7, "frames": [{"file_path": "./a", "transform_matrix": )" +
                           identity + "}]}");
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "a.png: image file not found");
  WriteTransforms(dir, R"({"camera_angle_x": 0.7, "frames": [{"file_path": "./a", "transform_matrix": [[1,2]]}]})");
  EXPECT_INPUT_ERROR(LoadBlenderScene(dir.string()), "frame 0: transform_matrix must be a 4x4 array");
}

}  // namespace
}  // namespace nerf
