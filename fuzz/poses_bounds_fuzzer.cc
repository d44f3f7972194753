// poses_bounds.npy: the array, its rows as LLFF cameras, and the layout of the cameras, as the
// LLFF loader reads them (for images of fern's images_8 size).
#include <Eigen/Core>
#include <vector>

#include "datasets/camera_conventions.h"
#include "datasets/llff_loader.h"
#include "datasets/npy.h"
#include "fuzz/fuzz_target.h"

namespace {

void FuzzPosesBounds(const std::string& bytes) {
  const std::string path = "fuzz/poses_bounds.npy";
  const nerf::LlffPosesBounds poses_bounds = nerf::PosesBoundsFromNpy(nerf::ParseNpy(bytes, path), path);
  FUZZ_CHECK(!poses_bounds.poses.empty() && poses_bounds.poses.size() == poses_bounds.bounds.size());
  std::vector<Eigen::Matrix4d> poses;
  for (size_t i = 0; i < poses_bounds.poses.size(); ++i) {
    nerf::View view;
    nerf::SetLlffCamera(poses_bounds, i, {504, 378, 3}, path, &view);
    FUZZ_CHECK(view.camera.fx > 0 && view.camera.fy > 0 && view.near > 0 && view.far > view.near);
    FUZZ_CHECK(view.world_from_cam.allFinite());
    poses.push_back(view.world_from_cam);
  }
  nerf::ClassifyCameraLayout(poses);
}

}  // namespace

NERF_FUZZ_TARGET(FuzzPosesBounds)
