#include "nerf/cameras/path_choice.h"

#include <algorithm>
#include <cstdio>
#include <limits>

#include "nerf/cameras/camera_path.h"
#include "util/error.h"
#include "util/median.h"

namespace nerf {

std::vector<double> DistancesToNearestCamera(const std::vector<Eigen::Matrix4d>& path,
                                             const std::vector<Eigen::Matrix4d>& cameras) {
  std::vector<double> distances;
  for (const Eigen::Matrix4d& pose : path) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Matrix4d& camera : cameras) {
      nearest = std::min(nearest, (pose.block<3, 1>(0, 3) - camera.block<3, 1>(0, 3)).norm());
    }
    distances.push_back(nearest);
  }
  return distances;
}

double NeighbourSpacing(const std::vector<Eigen::Matrix4d>& cameras) {
  if (cameras.size() < 2) return 0;
  std::vector<double> spacing;
  auto distance = [&](size_t a, size_t b) {
    return (cameras[a].block<3, 1>(0, 3) - cameras[b].block<3, 1>(0, 3)).norm();
  };
  for (size_t i = 0; i < cameras.size(); ++i) {
    double nearer = std::numeric_limits<double>::infinity();
    if (i > 0) nearer = std::min(nearer, distance(i, i - 1));
    if (i + 1 < cameras.size()) nearer = std::min(nearer, distance(i, i + 1));
    spacing.push_back(nearer);
  }
  return UpperMedian(spacing);
}

double WidestUnphotographedTurn(const PreparedScene& scene) {
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  if (poses.size() < 2) return 360;
  const Eigen::Vector3d focus = FocusPoint(scene), up = CameraUpDirection(poses);
  const Eigen::Vector3d e1 = up.unitOrthogonal(), e2 = up.cross(e1);
  std::vector<double> bearings;
  for (const Eigen::Matrix4d& pose : poses) {
    const Eigen::Vector3d offset = pose.block<3, 1>(0, 3) - focus;
    bearings.push_back(std::atan2(offset.dot(e2), offset.dot(e1)) * 180 / M_PI);
  }
  std::sort(bearings.begin(), bearings.end());
  double widest = bearings.front() + 360 - bearings.back();
  for (size_t i = 1; i < bearings.size(); ++i) widest = std::max(widest, bearings[i] - bearings[i - 1]);
  return widest;
}

PathChoice ChooseAutoPath(const PreparedScene& scene, int n_frames) {
  if (scene.kind == SceneKind::kForwardFacing) {
    return {"spiral", "the cameras are forward-facing: LLFF's spiral round the average camera"};
  }
  if (scene.kind == SceneKind::kSynthetic) {
    return {"circle", "a synthetic scene, its cameras all round the object: a circle at their distance and height"};
  }
  // Near any photo's camera (a held-out photo saw its place too), by the training cameras' spacing.
  std::vector<Eigen::Matrix4d> photographed;
  for (const PreparedView& view : scene.views) photographed.push_back(view.world_from_cam);
  const double spacing = NeighbourSpacing(TrainingCameraPoses(scene));
  const std::vector<double> away = DistancesToNearestCamera(OrbitPath(scene, n_frames), photographed);
  const size_t worst = std::max_element(away.begin(), away.end()) - away.begin();
  char text[400];
  if (away[worst] <= spacing) {
    std::snprintf(text, sizeof(text),
                  "every frame of the orbit stays within the median spacing between neighbouring training cameras "
                  "(%.4g) of a photo's camera: the walk goes all the way round (farthest frame %.2f spacings away)",
                  spacing, away[worst] / spacing);
    return {"orbit", text};
  }
  int beyond = 0;
  for (double d : away) beyond += d > spacing;
  std::snprintf(text, sizeof(text),
                "the orbit would leave the captured region: the photos leave a %.0f-degree turn round the subject "
                "unseen, and %d of its %d frames stand farther than the median spacing between neighbouring "
                "training cameras (%.4g) from every photo's camera (frame %zu: %.1f spacings); the path follows "
                "the capture instead",
                WidestUnphotographedTurn(scene), beyond, n_frames, spacing, worst,
                spacing > 0 ? away[worst] / spacing : 0.0);
  return {"capture", text};
}

}  // namespace nerf
