#include "datasets/camera_set_comparison.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

namespace nerf {
namespace {

Eigen::Matrix4d Pose(const Eigen::Matrix3d& world_from_cam_rotation, const Eigen::Vector3d& centre) {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.block<3, 3>(0, 0) = world_from_cam_rotation;
  pose.block<3, 1>(0, 3) = centre;
  return pose;
}

Eigen::Matrix3d Turn(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * M_PI / 180, axis.normalized()).toRotationMatrix();
}

// Six cameras on a ring, each turned a little differently.
std::vector<Eigen::Matrix4d> Ring() {
  std::vector<Eigen::Matrix4d> poses;
  for (int k = 0; k < 6; ++k) {
    const double a = k * M_PI / 3;
    poses.push_back(
        Pose(Turn(60 * k, {0, 0, 1}) * Turn(10 + 3 * k, {1, 0.2, 0}), {3 * std::cos(a), 3 * std::sin(a), 0.4 * k}));
  }
  return poses;
}

TEST(CameraSetComparison, ASimilarityOfTheWholeSetChangesNothing) {
  const std::vector<Eigen::Matrix4d> reference = Ring();
  Eigen::Matrix4d similarity = Eigen::Matrix4d::Identity();
  similarity.block<3, 3>(0, 0) = Turn(37, {1, 2, 3});
  similarity.block<3, 1>(0, 3) = Eigen::Vector3d(5, -2, 7);
  const double scale = 0.25;
  std::vector<Eigen::Matrix4d> moved;
  for (const Eigen::Matrix4d& pose : reference) {
    Eigen::Matrix4d m = similarity * pose;
    m.block<3, 1>(0, 3) =
        scale * (similarity.block<3, 3>(0, 0) * pose.block<3, 1>(0, 3)) + similarity.block<3, 1>(0, 3);
    moved.push_back(m);
  }
  const CameraSetDifference d = CompareCameraSets(moved, reference);
  EXPECT_EQ(d.cameras, 6);
  EXPECT_NEAR(d.mean_pairwise_rotation_deg, 0, 1e-5);
  EXPECT_NEAR(d.max_pairwise_rotation_deg, 0, 1e-5);
  EXPECT_NEAR(d.mean_centre_offset, 0, 1e-12);
  EXPECT_NEAR(d.max_centre_offset, 0, 1e-12);
  EXPECT_NEAR(d.mean_aligned_rotation_deg, 0, 1e-5);
  EXPECT_NEAR(d.scale, 1 / scale, 1e-9);
}

// One camera of n turned by 1 degree about its centre: it takes part in n - 1 of the n (n - 1) / 2
// pairs, so the mean over pairs is 2 / n degrees, the largest 1 degree; no centre moved.
TEST(CameraSetComparison, OneTurnedCameraIsInItsShareOfThePairs) {
  const std::vector<Eigen::Matrix4d> reference = Ring();
  std::vector<Eigen::Matrix4d> estimate = reference;
  estimate[2].block<3, 3>(0, 0) = Turn(1, {0.3, -1, 0.5}) * estimate[2].block<3, 3>(0, 0);
  const CameraSetDifference d = CompareCameraSets(estimate, reference);
  EXPECT_NEAR(d.mean_pairwise_rotation_deg, 2.0 / 6, 1e-6);
  EXPECT_NEAR(d.max_pairwise_rotation_deg, 1, 1e-6);
  EXPECT_NEAR(d.mean_centre_offset, 0, 1e-12);
  // The common rotation takes about a sixth of the turn: the turned camera keeps ~5/6 deg, the
  // other five get ~1/6 each.
  EXPECT_NEAR(d.mean_aligned_rotation_deg, (5.0 / 6 + 5 * (1.0 / 6)) / 6, 1e-3);
}

// Four centres on a square's corners, lifted alternately up and down by eps: a saddle, which no
// similarity can follow (the lift x*y is orthogonal to every similarity's displacement there), so
// every centre stays eps off, and the spread is the square's diagonal.
TEST(CameraSetComparison, ADeformationNoSimilarityFollowsStays) {
  const double eps = 1e-3;
  std::vector<Eigen::Matrix4d> square, saddle;
  const double corners[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  for (const auto& c : corners) {
    square.push_back(Pose(Eigen::Matrix3d::Identity(), {c[0], c[1], 0}));
    saddle.push_back(Pose(Eigen::Matrix3d::Identity(), {c[0], c[1], eps * c[0] * c[1]}));
  }
  const CameraSetDifference d = CompareCameraSets(square, saddle);
  const double spread = 2 * std::sqrt(2 + eps * eps);
  EXPECT_NEAR(d.mean_centre_offset, eps / spread, 1e-6 * eps);
  EXPECT_NEAR(d.max_centre_offset, eps / spread, 1e-6 * eps);
  EXPECT_NEAR(d.mean_pairwise_rotation_deg, 0, 1e-9);
}

TEST(CameraSetComparison, RefusesSetsOfDifferentSizes) {
  std::vector<Eigen::Matrix4d> three = Ring();
  three.resize(3);
  EXPECT_THROW(CompareCameraSets(three, Ring()), std::invalid_argument);
  EXPECT_THROW(CompareCameraSets({Ring()[0]}, {Ring()[0]}), std::invalid_argument);
}

TEST(CameraSetComparison, DescribesAndWritesTheFigures) {
  std::vector<Eigen::Matrix4d> estimate = Ring();
  estimate[2].block<3, 3>(0, 0) = Turn(1, {0, 0, 1}) * estimate[2].block<3, 3>(0, 0);
  const CameraSetDifference d = CompareCameraSets(estimate, Ring());
  EXPECT_NE(DescribeCameraSetDifference(d).find("0.3333 deg pairwise relative rotation (max 1.0000)"),
            std::string::npos);
  EXPECT_NE(CameraSetDifferenceJson(d).find("\"mean_pairwise_rotation_deg\": 0.333333"), std::string::npos);
}

}  // namespace
}  // namespace nerf
