#include "datasets/scene.h"

#include <cmath>

namespace nerf {

const char* SceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::kForwardFacing: return "forward-facing";
    case SceneKind::k360: return "360";
    case SceneKind::kSynthetic: return "synthetic";
  }
  return "unknown";
}

const char* SplitName(Split split) {
  switch (split) {
    case Split::kTrain: return "train";
    case Split::kVal: return "val";
    case Split::kTest: return "test";
  }
  return "unknown";
}

std::vector<int> Scene::ViewsInSplit(Split split) const {
  std::vector<int> indices;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    if (views[i].split == split) indices.push_back(i);
  }
  return indices;
}

SceneKind ClassifyCameraLayout(const std::vector<Eigen::Matrix4d>& world_from_cams) {
  Eigen::Vector3d mean_forward = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) mean_forward -= pose.block<3, 1>(0, 2);
  if (mean_forward.norm() < 1e-9) return SceneKind::k360;
  mean_forward.normalize();
  const double cos_limit = std::cos(45.0 * M_PI / 180.0);
  for (const Eigen::Matrix4d& pose : world_from_cams) {
    const Eigen::Vector3d forward = -pose.block<3, 1>(0, 2).normalized();
    if (forward.dot(mean_forward) < cos_limit) return SceneKind::k360;
  }
  return SceneKind::kForwardFacing;
}

}  // namespace nerf
