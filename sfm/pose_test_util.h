// Comparing recovered camera poses with reference poses, for the pose pipeline's tests.
#ifndef SFM_POSE_TEST_UTIL_H_
#define SFM_POSE_TEST_UTIL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace nerf {

struct PoseErrors {
  double mean_relative_rotation_deg = 0;  // over all pairs: angle between R_i^T R_j, estimate vs reference
  double mean_centre_error = 0;           // after a similarity alignment, as a fraction of the camera spread
  double scale = 1;                       // reference = scale * estimate
};

inline double RotationAngleDeg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI;
}

// Poses are world_from_cam (ours), the same cameras in the same order.
inline PoseErrors ComparePoses(const std::vector<Eigen::Matrix4d>& estimate,
                               const std::vector<Eigen::Matrix4d>& reference) {
  PoseErrors errors;
  const int n = static_cast<int>(estimate.size());
  int pairs = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d rel_est = estimate[i].block<3, 3>(0, 0).transpose() * estimate[j].block<3, 3>(0, 0);
      const Eigen::Matrix3d rel_ref = reference[i].block<3, 3>(0, 0).transpose() * reference[j].block<3, 3>(0, 0);
      errors.mean_relative_rotation_deg += RotationAngleDeg(rel_est.transpose() * rel_ref);
      ++pairs;
    }
  }
  errors.mean_relative_rotation_deg /= std::max(1, pairs);
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (int i = 0; i < n; ++i) {
    src.col(i) = estimate[i].block<3, 1>(0, 3);
    dst.col(i) = reference[i].block<3, 1>(0, 3);
  }
  const Eigen::Matrix4d align = Eigen::umeyama(src, dst, true);
  errors.scale = align.block<3, 3>(0, 0).determinant() > 0 ? std::cbrt(align.block<3, 3>(0, 0).determinant()) : 0;
  const Eigen::Vector3d mean = dst.rowwise().mean();
  double spread = 0, error = 0;
  for (int i = 0; i < n; ++i) {
    spread = std::max(spread, (dst.col(i) - mean).norm());
    error += (align.block<3, 3>(0, 0) * src.col(i) + align.block<3, 1>(0, 3) - dst.col(i)).norm();
  }
  errors.mean_centre_error = error / n / (2 * spread);
  return errors;
}

}  // namespace nerf

#endif  // SFM_POSE_TEST_UTIL_H_
