#include "sfm/llff_export.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "datasets/camera_conventions.h"
#include "util/error.h"

namespace nerf {
namespace {

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const double position = q / 100.0 * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(values.size() - 1, lo + 1);
  return values[lo] + (position - lo) * (values[hi] - values[lo]);
}

std::vector<const ColmapImage*> SortedImages(const ColmapModel& model) {
  std::vector<const ColmapImage*> images;
  for (const auto& [id, image] : model.images) images.push_back(&image);
  std::sort(images.begin(), images.end(), [](const ColmapImage* a, const ColmapImage* b) { return a->name < b->name; });
  return images;
}

}  // namespace

ExportedPoses ExportLlffPoses(const ColmapModel& model, const SceneIntrinsics& intrinsics) {
  ExportedPoses out;
  for (const ColmapImage* image : SortedImages(model)) {
    const Eigen::Matrix4d world_from_cam =
        WorldFromCamFromColmap(image->cam_from_world_rotation, image->cam_from_world_translation);
    // Depth along the viewing direction (-backwards) of every point the image observes.
    const Eigen::Vector3d centre = world_from_cam.block<3, 1>(0, 3);
    const Eigen::Vector3d forward = -world_from_cam.block<3, 1>(0, 2);
    std::vector<double> depths;
    for (uint64_t id : image->point3d_ids) {
      auto it = model.points.find(id);
      if (it != model.points.end()) depths.push_back((it->second.xyz - centre).dot(forward));
    }
    CheckInput(!depths.empty(), image->name, "registered image sees no 3D point; cannot bound its depth");
    out.names.push_back(image->name);
    out.poses_bounds.poses.push_back(
        LlffFromWorldFromCam(world_from_cam, intrinsics.height, intrinsics.width, intrinsics.fx));
    out.poses_bounds.bounds.emplace_back(Percentile(depths, 0.1), Percentile(depths, 99.9));
  }
  return out;
}

std::string TransformsJson(const SceneIntrinsics& intrinsics, const ExportedPoses& poses,
                           const std::vector<std::string>& file_names, const std::string& folder) {
  CheckInput(file_names.size() == poses.names.size(), "transforms.json", "needs one image file per pose");
  nlohmann::json root;
  root["fl_x"] = intrinsics.fx;
  root["fl_y"] = intrinsics.fy;
  root["cx"] = intrinsics.cx;
  root["cy"] = intrinsics.cy;
  root["w"] = intrinsics.width;
  root["h"] = intrinsics.height;
  root["camera_angle_x"] = 2.0 * std::atan(0.5 * intrinsics.width / intrinsics.fx);
  root["camera_model"] = intrinsics.model;
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < poses.names.size(); ++i) {
    const Eigen::Matrix4d m = OpenGlFromWorldFromCam(WorldFromCamFromLlff(poses.poses_bounds.poses[i]));
    nlohmann::json matrix = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) matrix.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    frames.push_back({{"file_path", folder + file_names[i]}, {"transform_matrix", matrix}});
  }
  root["frames"] = frames;
  return root.dump(2) + "\n";
}

}  // namespace nerf
