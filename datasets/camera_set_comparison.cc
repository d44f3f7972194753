#include "datasets/camera_set_comparison.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace nerf {

double RotationAngleDeg(const Eigen::Matrix3d& rotation) { return Eigen::AngleAxisd(rotation).angle() * 180.0 / M_PI; }

namespace {

Eigen::Matrix3d R(const Eigen::Matrix4d& pose) { return pose.block<3, 3>(0, 0); }

// The rotation nearest to `sum` (Frobenius), a proper rotation.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& sum) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
  flip(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * flip * svd.matrixV().transpose();
}

}  // namespace

CameraSetDifference CompareCameraSets(const std::vector<Eigen::Matrix4d>& first,
                                      const std::vector<Eigen::Matrix4d>& second) {
  if (first.size() != second.size()) {
    throw std::invalid_argument("CompareCameraSets: " + std::to_string(first.size()) + " cameras against " +
                                std::to_string(second.size()));
  }
  if (first.size() < 2) throw std::invalid_argument("CompareCameraSets: fewer than two cameras");
  const int n = static_cast<int>(first.size());
  CameraSetDifference d;
  d.cameras = n;

  int pairs = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d relative_first = R(first[i]).transpose() * R(first[j]);
      const Eigen::Matrix3d relative_second = R(second[i]).transpose() * R(second[j]);
      const double angle = RotationAngleDeg(relative_first.transpose() * relative_second);
      d.mean_pairwise_rotation_deg += angle;
      d.max_pairwise_rotation_deg = std::max(d.max_pairwise_rotation_deg, angle);
      ++pairs;
    }
  }
  d.mean_pairwise_rotation_deg /= pairs;

  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (int i = 0; i < n; ++i) {
    src.col(i) = first[i].block<3, 1>(0, 3);
    dst.col(i) = second[i].block<3, 1>(0, 3);
  }
  const Eigen::Matrix4d align = Eigen::umeyama(src, dst, /*with_scaling=*/true);
  const double det = align.block<3, 3>(0, 0).determinant();
  d.scale = det > 0 ? std::cbrt(det) : 0;
  const Eigen::Vector3d mean = dst.rowwise().mean();
  double radius = 0;
  for (int i = 0; i < n; ++i) radius = std::max(radius, (dst.col(i) - mean).norm());
  const double spread = 2 * radius;
  for (int i = 0; i < n; ++i) {
    const double offset =
        (align.block<3, 3>(0, 0) * src.col(i) + align.block<3, 1>(0, 3) - dst.col(i)).norm() / std::max(spread, 1e-300);
    d.mean_centre_offset += offset / n;
    d.max_centre_offset = std::max(d.max_centre_offset, offset);
  }

  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) sum += R(second[i]) * R(first[i]).transpose();
  const Eigen::Matrix3d common = NearestRotation(sum);
  for (int i = 0; i < n; ++i) {
    d.mean_aligned_rotation_deg += RotationAngleDeg((common * R(first[i])).transpose() * R(second[i])) / n;
  }
  return d;
}

std::string DescribeCameraSetDifference(const CameraSetDifference& d) {
  char text[320];
  std::snprintf(text, sizeof(text),
                "%.4f deg pairwise relative rotation (max %.4f), centres %.3f %% of the spread after a similarity "
                "alignment (max %.3f %%), %.4f deg after a common rotation",
                d.mean_pairwise_rotation_deg, d.max_pairwise_rotation_deg, 100 * d.mean_centre_offset,
                100 * d.max_centre_offset, d.mean_aligned_rotation_deg);
  return text;
}

std::string CameraSetDifferenceJson(const CameraSetDifference& d) {
  char text[400];
  std::snprintf(text, sizeof(text),
                "\"cameras\": %d, \"mean_pairwise_rotation_deg\": %.6f, \"max_pairwise_rotation_deg\": %.6f, "
                "\"mean_centre_offset_of_spread\": %.7f, \"max_centre_offset_of_spread\": %.7f, "
                "\"mean_aligned_rotation_deg\": %.6f, \"scale\": %.9g",
                d.cameras, d.mean_pairwise_rotation_deg, d.max_pairwise_rotation_deg, d.mean_centre_offset,
                d.max_centre_offset, d.mean_aligned_rotation_deg, d.scale);
  return text;
}

}  // namespace nerf
