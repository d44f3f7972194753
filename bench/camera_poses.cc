// Camera-refinement benchmark helper (issue: perturbed fern).
//
//   camera_poses perturb SCENE OUT [DEG] [FRACTION] [SEED]
//     Writes OUT/poses_bounds.npy: SCENE's poses with every training view (all but every 8th, the
//     held-out views nerf train keeps) turned by DEG degrees (default 1) about a random axis and its
//     centre moved by FRACTION (default 0.01) of the camera spread in a random direction (fixed
//     seed); held-out views unchanged. OUT/images* link to SCENE's image folders.
//   camera_poses toe-in SCENE OUT SLOPE_DEG
//     Writes OUT/poses_bounds.npy: SCENE's poses with every training view turned by a toe-in of
//     SLOPE_DEG degrees per spread (FitToeIn), and nothing else; held-out views unchanged.
//   camera_poses compare ESTIMATE.npy REFERENCE.npy
//     The training views' errors, in figures no choice of frame changes (pairwise relative
//     rotation, centres after a similarity alignment) and after a common rotation, as JSON; and
//     how much of the rotation error is the toe-in of a forward-facing rig (below).
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "datasets/camera_conventions.h"
#include "datasets/camera_set_comparison.h"
#include "datasets/llff_loader.h"

namespace fs = std::filesystem;
using namespace nerf;

namespace {

constexpr int kHoldout = 8;  // nerf train's LLFF split: views 0, 8, 16, ... are held out

std::vector<Eigen::Matrix4d> Poses(const LlffPosesBounds& poses_bounds) {
  std::vector<Eigen::Matrix4d> out;
  for (const Matrix35d& pose : poses_bounds.poses) out.push_back(WorldFromCamFromLlff(pose));
  return out;
}

Eigen::Vector3d MeanCentre(const std::vector<Eigen::Matrix4d>& poses) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& pose : poses) mean += pose.block<3, 1>(0, 3) / poses.size();
  return mean;
}

double Spread(const std::vector<Eigen::Matrix4d>& poses) {
  const Eigen::Vector3d mean = MeanCentre(poses);
  double radius = 0;
  for (const auto& pose : poses) radius = std::max(radius, (pose.block<3, 1>(0, 3) - mean).norm());
  return 2 * radius;  // as CompareCameraSets measures it
}

// OUT/poses_bounds.npy, and OUT/images* linked to SCENE's image folders.
void WriteScene(const std::string& scene, const std::string& out, const LlffPosesBounds& poses_bounds) {
  WriteLlffPosesBounds((fs::path(out) / "poses_bounds.npy").string(), poses_bounds);
  for (const auto& entry : fs::directory_iterator(scene)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("images", 0) == 0 && !fs::exists(fs::path(out) / name)) {
      fs::create_directory_symlink(fs::absolute(entry.path()), fs::path(out) / name);
    }
  }
}

// The rig's axes: the rotation nearest the cameras' mean rotation (theirs are within degrees).
Eigen::Matrix3d RigAxes(const std::vector<Eigen::Matrix4d>& poses) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& pose : poses) sum += pose.block<3, 3>(0, 0);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

// Every training view turned by the toe-in (FitToeIn below) of SLOPE degrees per spread: panned by
// SLOPE times its rightward offset and tilted by -SLOPE times its upward offset (offsets from the
// rig's middle, as fractions of the spread), the pattern of a shifted inverse depth.
int ToeInScene(const std::string& scene, const std::string& out, double slope_deg) {
  LlffPosesBounds poses_bounds = ReadLlffPosesBounds((fs::path(scene) / "poses_bounds.npy").string());
  const std::vector<Eigen::Matrix4d> poses = Poses(poses_bounds);
  const Eigen::Matrix3d rig_axes = RigAxes(poses);
  const Eigen::Vector3d mean_centre = MeanCentre(poses);
  const double spread = Spread(poses);
  fs::create_directories(out);
  for (size_t v = 0; v < poses.size(); ++v) {
    if (v % kHoldout == 0) continue;
    const Eigen::Vector3d offset = rig_axes.transpose() * (poses[v].block<3, 1>(0, 3) - mean_centre) / spread;
    const Eigen::Matrix3d rotation = poses[v].block<3, 3>(0, 0);
    const double degrees_to_radians = M_PI / 180;
    const Eigen::Matrix3d turn_in_camera =
        (Eigen::AngleAxisd(slope_deg * offset.x() * degrees_to_radians, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(-slope_deg * offset.y() * degrees_to_radians, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    Eigen::Matrix4d pose = poses[v];
    pose.block<3, 3>(0, 0) = rotation * turn_in_camera;
    const Matrix35d& llff = poses_bounds.poses[v];
    poses_bounds.poses[v] = LlffFromWorldFromCam(pose, llff(0, 4), llff(1, 4), llff(2, 4));
  }
  WriteScene(scene, out, poses_bounds);
  std::printf("turned %zu training views of %zu by a toe-in of %.3f deg per spread\n",
              poses.size() - (poses.size() + kHoldout - 1) / kHoldout, poses.size(), slope_deg);
  return 0;
}

int Perturb(const std::string& scene, const std::string& out, double degrees, double fraction, unsigned seed) {
  LlffPosesBounds poses_bounds = ReadLlffPosesBounds((fs::path(scene) / "poses_bounds.npy").string());
  const std::vector<Eigen::Matrix4d> poses = Poses(poses_bounds);
  const double spread = Spread(poses);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  fs::create_directories(out);
  for (size_t v = 0; v < poses.size(); ++v) {
    if (v % kHoldout == 0) continue;
    const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    const Eigen::Vector3d shift = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    Eigen::Matrix4d pose = poses[v];
    pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(degrees * M_PI / 180, axis).toRotationMatrix() * pose.block<3, 3>(0, 0);
    pose.block<3, 1>(0, 3) += fraction * spread * shift;
    const Matrix35d& llff = poses_bounds.poses[v];
    poses_bounds.poses[v] = LlffFromWorldFromCam(pose, llff(0, 4), llff(1, 4), llff(2, 4));
  }
  WriteScene(scene, out, poses_bounds);
  std::printf("perturbed %zu training views of %zu by %.2f deg and %.3f x spread (%.4f units)\n",
              poses.size() - (poses.size() + kHoldout - 1) / kHoldout, poses.size(), degrees, fraction,
              fraction * spread);
  return 0;
}

// Toe-in: cameras side by side, each turned towards (or away from) a common point by an angle in
// proportion to its offset from the rig's middle (pan with the offset to the right, tilt with the
// offset up), show the scene as a rig without the turn shows one whose inverse depth is shifted by
// a constant; for cameras in one plane facing along its normal it is exact to first order, so
// forward-facing photos barely tell it. Fitted by least squares to the rotation errors after the
// best common rotation, in the cameras' own axes: pan (about up) and tilt (about right) each an
// offset plus a slope on the centre's right and up offsets (as fractions of the spread).
struct ToeIn {
  double pan_per_right_deg = 0, tilt_per_up_deg = 0;  // slopes: degrees per spread
  double rotation_rms_deg = 0;                        // pan, tilt and roll errors, all cameras
  double rotation_rms_without_toe_in_deg = 0;         // with both fits taken out
};

ToeIn FitToeIn(const std::vector<Eigen::Matrix4d>& estimate, const std::vector<Eigen::Matrix4d>& reference) {
  const int n = static_cast<int>(estimate.size());
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) sum += estimate[i].block<3, 3>(0, 0) * reference[i].block<3, 3>(0, 0).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d common = svd.matrixU() * svd.matrixV().transpose();
  if (common.determinant() < 0) {
    Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
    flip(2, 2) = -1;
    common = svd.matrixU() * flip * svd.matrixV().transpose();
  }
  const Eigen::Matrix3d rig_axes = RigAxes(reference);
  const Eigen::Vector3d mean_centre = MeanCentre(reference);
  const double spread = Spread(reference);
  Eigen::MatrixXd design(n, 3);
  Eigen::VectorXd pan(n), tilt(n);
  double squares = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d reference_rotation = reference[i].block<3, 3>(0, 0);
    const Eigen::AngleAxisd error(common.transpose() * estimate[i].block<3, 3>(0, 0) * reference_rotation.transpose());
    const Eigen::Vector3d in_camera = reference_rotation.transpose() * (error.angle() * error.axis()) * 180 / M_PI;
    const Eigen::Vector3d offset = rig_axes.transpose() * (reference[i].block<3, 1>(0, 3) - mean_centre) / spread;
    design.row(i) << 1, offset.x(), offset.y();
    tilt(i) = in_camera.x();  // about the camera's right axis
    pan(i) = in_camera.y();   // about its up axis
    squares += in_camera.squaredNorm();
  }
  const Eigen::Vector3d pan_fit = design.colPivHouseholderQr().solve(pan);
  const Eigen::Vector3d tilt_fit = design.colPivHouseholderQr().solve(tilt);
  ToeIn toe_in;
  toe_in.pan_per_right_deg = pan_fit(1);
  toe_in.tilt_per_up_deg = tilt_fit(2);
  toe_in.rotation_rms_deg = std::sqrt(squares / n);
  // The toe-in taken out: each camera's pan less its slope on the right offset, its tilt less its
  // slope on the up offset (the constant parts are the common rotation's, already out).
  double left = squares;
  for (int i = 0; i < n; ++i) {
    left += std::pow(pan(i) - pan_fit(1) * design(i, 1), 2) - pan(i) * pan(i);
    left += std::pow(tilt(i) - tilt_fit(2) * design(i, 2), 2) - tilt(i) * tilt(i);
  }
  toe_in.rotation_rms_without_toe_in_deg = std::sqrt(std::max(0.0, left) / n);
  return toe_in;
}

int Compare(const std::string& estimate_path, const std::string& reference_path) {
  const std::vector<Eigen::Matrix4d> all_estimate = Poses(ReadLlffPosesBounds(estimate_path));
  const std::vector<Eigen::Matrix4d> all_reference = Poses(ReadLlffPosesBounds(reference_path));
  if (all_estimate.size() != all_reference.size()) {
    std::fprintf(stderr, "%s and %s hold different view counts\n", estimate_path.c_str(), reference_path.c_str());
    return 1;
  }
  std::vector<Eigen::Matrix4d> estimate, reference;
  for (size_t v = 0; v < all_estimate.size(); ++v) {
    if (v % kHoldout == 0) continue;
    estimate.push_back(all_estimate[v]);
    reference.push_back(all_reference[v]);
  }
  // Pairwise relative rotations, centres after a similarity alignment, and rotations after the
  // best common rotation (datasets/camera_set_comparison.h).
  const ToeIn toe_in = FitToeIn(estimate, reference);
  std::printf(
      "{%s, \"toe_in_pan_per_right_deg\": %.6f, \"toe_in_tilt_per_up_deg\": %.6f, \"rotation_rms_deg\": %.6f, "
      "\"rotation_rms_without_toe_in_deg\": %.6f}\n",
      CameraSetDifferenceJson(CompareCameraSets(estimate, reference)).c_str(), toe_in.pan_per_right_deg,
      toe_in.tilt_per_up_deg, toe_in.rotation_rms_deg, toe_in.rotation_rms_without_toe_in_deg);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "perturb" && argc >= 4) {
      return Perturb(argv[2], argv[3], argc > 4 ? std::stod(argv[4]) : 1.0, argc > 5 ? std::stod(argv[5]) : 0.01,
                     argc > 6 ? std::stoul(argv[6]) : 1u);
    }
    if (mode == "compare" && argc == 4) return Compare(argv[2], argv[3]);
    if (mode == "toe-in" && argc == 5) return ToeInScene(argv[2], argv[3], std::stod(argv[4]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "camera_poses: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr,
               "usage: camera_poses perturb SCENE OUT [DEG] [FRACTION] [SEED]\n"
               "       camera_poses compare ESTIMATE.npy REFERENCE.npy\n"
               "       camera_poses toe-in SCENE OUT SLOPE_DEG\n");
  return 2;
}
