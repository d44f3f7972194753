// The pose pipeline end to end on a synthetic scene: textured planes rendered from known cameras,
// poses recovered by COLMAP, compared after a similarity alignment. Plus the failures it must name.
#include "sfm/pose_pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "datasets/image.h"
#include "datasets/llff_loader.h"
#include "sfm/pose_test_util.h"
#include "sfm/synthetic_scene_test_util.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

std::vector<Eigen::Matrix4d> SyntheticCameras() {
  std::vector<Eigen::Matrix4d> cameras;
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 6; ++col) {
      Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
      const double yaw = (col - 2.5) * 0.04, pitch = (row - 0.5) * 0.06;
      pose.block<3, 3>(0, 0) = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX())).toRotationMatrix();
      pose.block<3, 1>(0, 3) = Eigen::Vector3d((col - 2.5) * 0.25, (row - 0.5) * 0.3, 0.2 * (col % 2));
      cameras.push_back(pose);
    }
  }
  return cameras;
}

TEST(PosePipeline, RecoversKnownCamerasOfASyntheticScene) {
  const fs::path dir = MakeTestTempDir();
  const std::vector<Eigen::Matrix4d> truth = SyntheticCameras();
  const int width = 480, height = 360;
  const double focal = 420;
  fs::create_directories(dir / "photos");
  for (size_t k = 0; k < truth.size(); ++k) {
    WriteImage((dir / "photos" / StrCat("view_", k < 10 ? "0" : "", k, ".png")).string(),
               RenderPlanes(truth[k], width, height, focal));
  }
  std::ofstream(dir / "photos" / "notes.txt") << "not an image";
  PosePipelineOptions options;
  const PosePipelineReport report = RecoverPoses((dir / "photos").string(), (dir / "scene").string(), options);
  EXPECT_EQ(report.n_registered, truth.size());
  ASSERT_EQ(report.warnings.size(), 1u);  // the .txt file
  EXPECT_LT(report.mean_reprojection_error, 1.0);

  const LlffPosesBounds recovered = ReadLlffPosesBounds((dir / "scene" / "poses_bounds.npy").string());
  ASSERT_EQ(recovered.poses.size(), truth.size());
  std::vector<Eigen::Matrix4d> estimate;
  for (const Matrix35d& pose : recovered.poses) estimate.push_back(WorldFromCamFromLlff(pose));
  const PoseErrors errors = ComparePoses(estimate, truth);
  // Tolerances for 12 noise-free 480x360 views with 8-bit quantisation: COLMAP's bundle adjustment
  // typically lands within 0.05 degrees and 0.2 % here; ten times that margin still fails any
  // convention error (those are tens of degrees).
  EXPECT_LT(errors.mean_relative_rotation_deg, 0.5);
  EXPECT_LT(errors.mean_centre_error, 0.02);
  EXPECT_NEAR(recovered.poses[0](2, 4) / focal, 1.0, 0.03);
  EXPECT_EQ(recovered.poses[0](1, 4), width);
  // Depth bounds, in the reference scale: the planes lie 1.2 to ~7 units away.
  EXPECT_GT(recovered.bounds[0](0) * errors.scale, 0.8);
  EXPECT_LT(recovered.bounds[0](1) * errors.scale, 9.0);
  // The scene loads; a rerun with the same photos reuses COLMAP's model.
  EXPECT_EQ(LoadLlffScene((dir / "scene").string()).views.size(), truth.size());
  EXPECT_TRUE(RecoverPoses((dir / "photos").string(), (dir / "scene").string(), options).reused);
}

TEST(PosePipeline, NamesBadInput) {
  const fs::path dir = MakeTestTempDir();
  fs::create_directories(dir / "empty");
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "empty").string(), (dir / "out").string(), {}), "contains no images");
  fs::create_directories(dir / "text");
  std::ofstream(dir / "text" / "a.txt") << "x";
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "text").string(), (dir / "out").string(), {}), "contains no images");
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "missing").string(), (dir / "out").string(), {}), "image folder not found");
  fs::create_directories(dir / "few");
  WriteImage((dir / "few" / "a.png").string(), Image(8, 8, 3));
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "few").string(), (dir / "out").string(), {}), "at least 3");
  fs::create_directories(dir / "mixed");
  for (int k = 0; k < 3; ++k) WriteImage((dir / "mixed" / StrCat(k, ".png")).string(), Image(8 + k, 8, 3));
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "mixed").string(), (dir / "out").string(), {}), "mixed resolutions");
  fs::create_directories(dir / "broken");
  for (int k = 0; k < 3; ++k) WriteImage((dir / "broken" / StrCat(k, ".png")).string(), Image(8, 8, 3));
  std::ofstream(dir / "broken" / "3.jpg") << "garbage";
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "broken").string(), (dir / "out").string(), {}), "3.jpg: cannot read image");
  EXPECT_FALSE(fs::exists(dir / "out" / "poses_bounds.npy"));
}

}  // namespace
}  // namespace nerf
