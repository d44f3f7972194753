#include "sfm/isolated_cameras.h"

#include <algorithm>
#include <limits>

#include "datasets/camera_conventions.h"

namespace nerf {

std::vector<IsolatedCamera> FindIsolatedCameras(const std::vector<Eigen::Vector3d>& centres, double max_isolation) {
  std::vector<IsolatedCamera> isolated;
  const size_t n = centres.size();
  if (max_isolation <= 0 || n < kMinCamerasForIsolation) return isolated;
  // Brute force: captures have hundreds of photos, a few thousand video frames at most.
  std::vector<double> nearest(n, std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const double d = (centres[i] - centres[j]).norm();
      nearest[i] = std::min(nearest[i], d);
      nearest[j] = std::min(nearest[j], d);
    }
  }
  std::vector<double> sorted = nearest;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double median = sorted[n / 2];
  if (!(median > 0)) return isolated;  // photos from (nearly) one spot: no spacing to compare with
  for (size_t i = 0; i < n; ++i) {
    const double isolation = nearest[i] / median;
    if (isolation > max_isolation) isolated.push_back({i, isolation});
  }
  std::sort(isolated.begin(), isolated.end(),
            [](const IsolatedCamera& a, const IsolatedCamera& b) { return a.isolation > b.isolation; });
  return isolated;
}

std::vector<RemovedImage> RemoveIsolatedImages(double max_isolation, ColmapModel* model) {
  std::vector<uint32_t> ids;
  std::vector<Eigen::Vector3d> centres;
  for (const auto& [id, image] : model->images) {
    ids.push_back(id);
    centres.push_back(
        WorldFromCamFromColmap(image.cam_from_world_rotation, image.cam_from_world_translation).block<3, 1>(0, 3));
  }
  std::vector<RemovedImage> removed;
  for (const IsolatedCamera& camera : FindIsolatedCameras(centres, max_isolation)) {
    removed.push_back({model->images.at(ids[camera.index]).name, camera.isolation});
    model->images.erase(ids[camera.index]);
  }
  return removed;
}

}  // namespace nerf
