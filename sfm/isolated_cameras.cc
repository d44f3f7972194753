#include "sfm/isolated_cameras.h"

#include <algorithm>
#include <limits>
#include <map>

#include "datasets/camera_conventions.h"
#include "util/median.h"

namespace nerf {
namespace {

// IsolatedCameras or RemovedImages, most isolated first.
template <typename Camera>
void MostIsolatedFirst(std::vector<Camera>* cameras) {
  std::sort(cameras->begin(), cameras->end(),
            [](const Camera& a, const Camera& b) { return a.isolation > b.isolation; });
}

}  // namespace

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
  const double median = UpperMedian(nearest);
  if (!(median > 0)) return isolated;  // photos from (nearly) one spot: no spacing to compare with
  for (size_t i = 0; i < n; ++i) {
    const double isolation = nearest[i] / median;
    if (isolation > max_isolation) isolated.push_back({i, isolation});
  }
  MostIsolatedFirst(&isolated);
  return isolated;
}

std::vector<IsolatedCamera> FindCaptureOrderJumps(const std::vector<Eigen::Vector3d>& centres_in_order,
                                                  double max_jump) {
  std::vector<IsolatedCamera> jumps;
  const size_t n = centres_in_order.size();
  if (max_jump <= 0 || n < kMinCamerasForIsolation) return jumps;
  std::vector<double> steps(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) steps[i] = (centres_in_order[i + 1] - centres_in_order[i]).norm();
  const double median = UpperMedian(steps);
  if (!(median > 0)) return jumps;  // photos from (nearly) one spot
  for (size_t i = 1; i + 1 < n; ++i) {
    const double shorter = std::min(steps[i - 1], steps[i]);
    // A spike: the walk resumes next to where it left off. Photos taken while the camera moved
    // fast (a video that pauses, then pans) have long steps too, but the walk goes on from them.
    const double gap = (centres_in_order[i + 1] - centres_in_order[i - 1]).norm();
    if (shorter > max_jump * median && gap < 0.5 * shorter) jumps.push_back({i, shorter / median});
  }
  MostIsolatedFirst(&jumps);
  return jumps;
}

std::vector<RemovedImage> RemoveIsolatedImages(double max_isolation, bool in_capture_order, ColmapModel* model) {
  std::vector<uint32_t> ids;
  for (const auto& [id, image] : model->images) ids.push_back(id);
  // In capture order: the photos' names sort in it (sfm/matcher_choice.h).
  std::sort(ids.begin(), ids.end(),
            [&](uint32_t a, uint32_t b) { return model->images.at(a).name < model->images.at(b).name; });
  std::vector<Eigen::Vector3d> centres;
  for (uint32_t id : ids) {
    const ColmapImage& image = model->images.at(id);
    centres.push_back(
        WorldFromCamFromColmap(image.cam_from_world_rotation, image.cam_from_world_translation).block<3, 1>(0, 3));
  }
  // Each camera once, at the larger of its two measures.
  std::map<size_t, RemovedImage> flagged;
  for (const IsolatedCamera& camera : FindIsolatedCameras(centres, max_isolation)) {
    flagged[camera.index] = {model->images.at(ids[camera.index]).name, camera.isolation, false};
  }
  if (in_capture_order) {
    for (const IsolatedCamera& camera : FindCaptureOrderJumps(centres, max_isolation)) {
      RemovedImage& image = flagged[camera.index];
      if (camera.isolation > image.isolation)
        image = {model->images.at(ids[camera.index]).name, camera.isolation, true};
    }
  }
  std::vector<RemovedImage> removed;
  for (const auto& [index, image] : flagged) {
    removed.push_back(image);
    model->images.erase(ids[index]);
  }
  MostIsolatedFirst(&removed);
  return removed;
}

}  // namespace nerf
