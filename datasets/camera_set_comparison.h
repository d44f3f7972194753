// How far one set of camera poses is from another set of the same cameras, in figures that no
// choice of world frame changes.
//
// Two estimates of a capture's cameras (COLMAP's and a reference; the input poses and the poses a
// training run refined) can differ by a similarity (rotation, translation, scale) that changes
// nothing the photos see. Comparing them camera by camera in one frame measures that choice as
// much as the cameras. These figures leave it out:
//
//   pairwise relative rotation: for every pair (i, j), the angle between the rotation from camera j
//     to camera i in one set (R_i^T R_j) and in the other; a rotation of the whole set changes none
//     of them.
//   centres after a similarity alignment: the similarity that maps the first set's centres best
//     onto the second's in least squares (Umeyama), then each centre's distance to its counterpart,
//     as a fraction of the second set's spread (twice the largest distance of a centre from their
//     mean).
//   aligned rotation: each camera's rotation error after the one rotation that aligns the two sets'
//     rotations best (the rotation nearest to sum R_b R_a^T). For forward-facing captures, whose
//     centres span too little to fix a rotation, this is the absolute figure to quote.
//
// Poses are world_from_cam (datasets/camera_conventions.h), the same cameras in the same order.
#ifndef DATASETS_CAMERA_SET_COMPARISON_H_
#define DATASETS_CAMERA_SET_COMPARISON_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace nerf {

struct CameraSetDifference {
  int cameras = 0;
  double mean_pairwise_rotation_deg = 0;  // over all pairs of cameras
  double max_pairwise_rotation_deg = 0;
  double mean_centre_offset = 0;  // after the similarity alignment, as a fraction of the spread
  double max_centre_offset = 0;
  double mean_aligned_rotation_deg = 0;  // after the best common rotation
  double scale = 1;                      // the alignment's scale: second = scale * first (+ rotation, shift)
};

// The difference of `first` from `second` (throws std::invalid_argument when their sizes differ,
// or there are fewer than two cameras).
CameraSetDifference CompareCameraSets(const std::vector<Eigen::Matrix4d>& first,
                                      const std::vector<Eigen::Matrix4d>& second);

// The angle of a rotation matrix, in degrees.
double RotationAngleDeg(const Eigen::Matrix3d& rotation);

// One line for people: "0.0812 deg pairwise relative rotation (max 0.2104), centres 0.214 % of the
// spread after a similarity alignment (max 0.611 %), 0.0415 deg after a common rotation".
std::string DescribeCameraSetDifference(const CameraSetDifference& difference);
// The figures as a JSON object's members (for OUT/cameras/ and the benches).
std::string CameraSetDifferenceJson(const CameraSetDifference& difference);

}  // namespace nerf

#endif  // DATASETS_CAMERA_SET_COMPARISON_H_
