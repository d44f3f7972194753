#include "pipeline/camera_export.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "datasets/camera_conventions.h"
#include "datasets/llff_loader.h"
#include "nerf/models/stub_model.h"
#include "util/atomic_file.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// A model whose refined cameras are the scene's own poses, each turned by `degrees` about z (only
// view `only_view` where that is not -1).
class FixedCamerasModel : public StubModel {
 public:
  FixedCamerasModel(const PreparedScene& scene, double degrees, int only_view = -1)
      : scene_(scene), degrees_(degrees), only_view_(only_view) {}
  bool RefinedCameras(std::vector<Eigen::Matrix4d>* poses, double* focal_scale) const override {
    poses->clear();
    for (size_t v = 0; v < scene_.views.size(); ++v) {
      Eigen::Matrix4d pose = scene_.views[v].world_from_cam;
      if (only_view_ < 0 || static_cast<int>(v) == only_view_) {
        pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(degrees_ * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                 pose.block<3, 3>(0, 0);
      }
      poses->push_back(pose);
    }
    *focal_scale = 1.0;
    return true;
  }

 private:
  const PreparedScene& scene_;
  double degrees_;
  int only_view_;
};

LoadedScene EmbeddedFern() {
  PipelineConfig config;
  config.llff_downsample = 1;
  return LoadSceneForTraining(EmbeddedDataDir() + "/fern", config, /*load_images=*/false);
}

// The normalisation's inverse takes every prepared pose back to the loaded one (LLFF: scaled,
// re-centred; NDC does not change poses).
TEST(CameraExport, NormalisedPosesMapBackToTheInputFrame) {
  const LoadedScene loaded = EmbeddedFern();
  ASSERT_NE(loaded.prepared.scale, 1.0);
  for (size_t v = 0; v < loaded.scene.views.size(); ++v) {
    const Eigen::Matrix4d back = WorldPoseFromNormalised(loaded.prepared, loaded.prepared.views[v].world_from_cam);
    EXPECT_LT((back - loaded.scene.views[v].world_from_cam).norm(), 1e-9) << loaded.scene.views[v].name;
  }
}

// Unchanged cameras are written as the input's poses and bounds; a change in the normalised frame
// shows up in the written file.
TEST(CameraExport, WritesTheInputPosesWhenNothingChanged) {
  const LoadedScene loaded = EmbeddedFern();
  const fs::path out = MakeTestTempDir();
  ASSERT_EQ(WriteRefinedCameras(out.string(), loaded, FixedCamerasModel(loaded.prepared, 0.0)).folder,
            (out / "cameras").string());
  const LlffPosesBounds written = ReadLlffPosesBounds((out / "cameras" / "poses_bounds.npy").string());
  const LlffPosesBounds input = ReadLlffPosesBounds(EmbeddedDataDir() + "/fern/poses_bounds.npy");
  ASSERT_EQ(written.poses.size(), input.poses.size());
  for (size_t v = 0; v < input.poses.size(); ++v) {
    EXPECT_LT((WorldFromCamFromLlff(written.poses[v]) - WorldFromCamFromLlff(input.poses[v])).norm(), 1e-6);
    EXPECT_NEAR(written.bounds[v].x(), input.bounds[v].x(), 1e-9);
    EXPECT_NEAR(written.bounds[v].y(), input.bounds[v].y(), 1e-9);
  }
  EXPECT_TRUE(fs::exists(out / "cameras" / "transforms.json"));

  ASSERT_FALSE(WriteRefinedCameras(out.string(), loaded, FixedCamerasModel(loaded.prepared, 0.5)).folder.empty());
  const LlffPosesBounds turned = ReadLlffPosesBounds((out / "cameras" / "poses_bounds.npy").string());
  const Eigen::Matrix3d relative = WorldFromCamFromLlff(turned.poses[3]).block<3, 3>(0, 0) *
                                   WorldFromCamFromLlff(input.poses[3]).block<3, 3>(0, 0).transpose();
  EXPECT_NEAR(Eigen::AngleAxisd(relative).angle() * 180 / M_PI, 0.5, 1e-6);
}

// How far the cameras moved, without a choice of frame: one training camera of the 17 (views 0, 8
// and 16 are held out) turned by 0.5 deg takes part in 16 of the 136 pairs, so the pairwise mean is
// 0.5 * 2 / 17 deg; no centre moved. Training prints it and writes it to cameras/refinement.json.
TEST(CameraExport, ReportsHowFarTheTrainingCamerasMovedInFiguresNoFrameChanges) {
  const LoadedScene loaded = EmbeddedFern();
  const fs::path out = MakeTestTempDir();
  const RefinedCamerasReport report =
      WriteRefinedCameras(out.string(), loaded, FixedCamerasModel(loaded.prepared, 0.5, /*only_view=*/3));
  ASSERT_EQ(report.moved_from_input.cameras, 17);
  EXPECT_NEAR(report.moved_from_input.mean_pairwise_rotation_deg, 0.5 * 2 / 17, 1e-6);
  EXPECT_NEAR(report.moved_from_input.max_pairwise_rotation_deg, 0.5, 1e-6);
  EXPECT_NEAR(report.moved_from_input.mean_centre_offset, 0, 1e-9);
  const auto json = nlohmann::json::parse(ReadFileToString((out / "cameras" / "refinement.json").string()));
  EXPECT_EQ(json["focal_scale"], 1.0);
  EXPECT_NEAR(json["training_views_moved_from_input"]["mean_pairwise_rotation_deg"].get<double>(), 0.5 * 2 / 17, 1e-6);
  EXPECT_NEAR(json["training_views_moved_from_input"]["max_centre_offset_of_spread"].get<double>(), 0, 1e-6);
  EXPECT_NE(DescribeRefinedCameras(report).find("moved from the input poses by 0.0588 deg pairwise relative rotation"),
            std::string::npos)
      << DescribeRefinedCameras(report);
}

}  // namespace
}  // namespace nerf
