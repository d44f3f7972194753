// Slow (label "slow"): the pose pipeline on the 20 full-resolution fern photos against LLFF's
// reference poses_bounds.npy. Goals: 20/20 registered, mean relative rotation error <= 0.1 deg,
// mean centre error <= 1 % of the camera spread after a similarity alignment, focal within 2 %,
// near/far within 10 %, and COLMAP within 3 minutes on 2 cores.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "datasets/camera_set_comparison.h"
#include "datasets/llff_loader.h"
#include "sfm/pose_pipeline.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

TEST(FernPoses, MatchTheReferenceWithinTheGoals) {
  NERF_REQUIRE_SHARED_DATA();
  const fs::path scene = MakeTestTempDir() / "scene";
  const auto start = std::chrono::steady_clock::now();
  const PosePipelineReport report = RecoverPoses(SharedDataDir() + "/fern/images", scene.string(), {});
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double colmap_seconds = 0;
  for (const ColmapStageReport& stage : report.stages) colmap_seconds += stage.seconds;
  ASSERT_EQ(report.n_registered, 20u);
  const LlffPosesBounds reference = ReadLlffPosesBounds(SharedDataDir() + "/fern/poses_bounds.npy");
  const LlffPosesBounds recovered = ReadLlffPosesBounds((scene / "poses_bounds.npy").string());
  ASSERT_EQ(recovered.poses.size(), 20u);
  std::vector<Eigen::Matrix4d> estimate, truth;
  double focal_error = 0, near_error = 0, far_error = 0;
  const CameraSetDifference first = [&] {
    for (int i = 0; i < 20; ++i) {
      estimate.push_back(WorldFromCamFromLlff(recovered.poses[i]));
      truth.push_back(WorldFromCamFromLlff(reference.poses[i]));
    }
    return CompareCameraSets(estimate, truth);
  }();
  for (int i = 0; i < 20; ++i) {
    focal_error = std::max(focal_error, std::abs(recovered.poses[i](2, 4) / reference.poses[i](2, 4) - 1));
    near_error = std::max(near_error, std::abs(recovered.bounds[i](0) * first.scale / reference.bounds[i](0) - 1));
    far_error = std::max(far_error, std::abs(recovered.bounds[i](1) * first.scale / reference.bounds[i](1) - 1));
  }
  std::cout << "fern: COLMAP " << colmap_seconds << " s (pipeline " << seconds << " s), rotation "
            << first.mean_pairwise_rotation_deg << " deg, centre " << 100 * first.mean_centre_offset
            << " % of spread, focal " << 100 * focal_error << " %, near " << 100 * near_error << " %, far "
            << 100 * far_error << " % (max over views)\n";
  EXPECT_LE(first.mean_pairwise_rotation_deg, 0.1);
  EXPECT_LE(first.mean_centre_offset, 0.01);
  EXPECT_LE(focal_error, 0.02);
  EXPECT_LE(near_error, 0.10);
  EXPECT_LE(far_error, 0.10);
  EXPECT_LE(colmap_seconds, 180.0);
}

}  // namespace
}  // namespace nerf
