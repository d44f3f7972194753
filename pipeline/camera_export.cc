#include "pipeline/camera_export.h"

#include <cstdio>
#include <filesystem>

#include "datasets/camera_conventions.h"
#include "datasets/llff_loader.h"
#include "sfm/llff_export.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

Eigen::Matrix4d WorldPoseFromNormalised(const PreparedScene& scene, const Eigen::Matrix4d& normalised_from_cam) {
  // normalised = N D world D^-1 (nerf/cameras/scene_setup.h: x_normalised = N (scale x_world), the camera
  // frame scaled alike), so world = D^-1 N^-1 normalised D.
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity(), unscale = Eigen::Matrix4d::Identity();
  scale.block<3, 3>(0, 0) *= scene.scale;
  unscale.block<3, 3>(0, 0) /= scene.scale;
  return unscale * scene.normalized_from_world.inverse() * normalised_from_cam * scale;
}

Eigen::Matrix4d NormalisedPoseFromWorld(const PreparedScene& scene, const Eigen::Matrix4d& world_from_cam) {
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity(), unscale = Eigen::Matrix4d::Identity();
  scale.block<3, 3>(0, 0) *= scene.scale;
  unscale.block<3, 3>(0, 0) /= scene.scale;
  return scene.normalized_from_world * scale * world_from_cam * unscale;
}

void WriteCameras(const std::string& folder, const LoadedScene& loaded, const std::vector<Eigen::Matrix4d>& poses,
                  double focal_scale) {
  const PreparedScene& prepared = loaded.prepared;
  const PinholeCamera& camera = prepared.views.front().camera;
  SceneIntrinsics intrinsics;
  intrinsics.width = camera.width;
  intrinsics.height = camera.height;
  intrinsics.fx = camera.fx * focal_scale;
  intrinsics.fy = camera.fy * focal_scale;
  intrinsics.cx = camera.cx;
  intrinsics.cy = camera.cy;
  ExportedPoses exported;
  std::vector<std::string> paths;
  for (size_t v = 0; v < prepared.views.size(); ++v) {
    const View& view = loaded.scene.views[v];
    exported.names.push_back(view.name);
    paths.push_back(fs::absolute(view.image_path).string());
    exported.poses_bounds.poses.push_back(LlffFromWorldFromCam(WorldPoseFromNormalised(prepared, poses[v]),
                                                               intrinsics.height, intrinsics.width, intrinsics.fx));
    exported.poses_bounds.bounds.emplace_back(view.near, view.far);
  }
  fs::create_directories(folder);
  WriteLlffPosesBounds((fs::path(folder) / "poses_bounds.npy").string(), exported.poses_bounds);
  WriteStringAtomically((fs::path(folder) / "transforms.json").string(), TransformsJson(intrinsics, exported, paths, ""));
}

RefinedCamerasReport WriteRefinedCameras(const std::string& out_dir, const LoadedScene& loaded,
                                         const TrainableModel& model) {
  RefinedCamerasReport report;
  std::vector<Eigen::Matrix4d> poses;
  if (!model.RefinedCameras(&poses, &report.focal_scale)) return report;
  report.folder = (fs::path(out_dir) / "cameras").string();
  WriteCameras(report.folder, loaded, poses, report.focal_scale);
  std::vector<Eigen::Matrix4d> input, refined;
  for (int v : loaded.scene.ViewsInSplit(Split::kTrain)) {
    input.push_back(loaded.scene.views[v].world_from_cam);
    refined.push_back(WorldPoseFromNormalised(loaded.prepared, poses[v]));
  }
  if (refined.size() >= 2) report.moved_from_input = CompareCameraSets(refined, input);
  char focal[32];
  std::snprintf(focal, sizeof(focal), "%.9g", report.focal_scale);
  WriteStringAtomically((fs::path(report.folder) / "refinement.json").string(),
                        StrCat("{\n  \"focal_scale\": ", focal, ",\n  \"training_views_moved_from_input\": {",
                               CameraSetDifferenceJson(report.moved_from_input), "}\n}\n"));
  return report;
}

std::string DescribeRefinedCameras(const RefinedCamerasReport& report) {
  std::string text = StrCat("Refined cameras: ", report.folder, " (poses_bounds.npy, transforms.json, refinement.json)");
  if (report.moved_from_input.cameras >= 2) {
    text += StrCat("; moved from the input poses by ", DescribeCameraSetDifference(report.moved_from_input));
  }
  return text;
}

}  // namespace nerf
