// Camera-refinement benchmark helper (issue: perturbed fern).
//
//   camera_poses perturb SCENE OUT [DEG] [FRACTION] [SEED]
//     Writes OUT/poses_bounds.npy: SCENE's poses with every training view (all but every 8th, the
//     held-out views nerf train keeps) turned by DEG degrees (default 1) about a random axis and its
//     centre moved by FRACTION (default 0.01) of the camera spread in a random direction (fixed
//     seed); held-out views unchanged. OUT/images* link to SCENE's image folders.
//   camera_poses compare ESTIMATE.npy REFERENCE.npy
//     The training views' errors, in figures no choice of frame changes (pairwise relative
//     rotation, centres after a similarity alignment) and after a common rotation, as JSON.
#include <Eigen/Geometry>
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

double Spread(const std::vector<Eigen::Matrix4d>& poses) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& pose : poses) mean += pose.block<3, 1>(0, 3) / poses.size();
  double radius = 0;
  for (const auto& pose : poses) radius = std::max(radius, (pose.block<3, 1>(0, 3) - mean).norm());
  return 2 * radius;  // as CompareCameraSets measures it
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
  WriteLlffPosesBounds((fs::path(out) / "poses_bounds.npy").string(), poses_bounds);
  for (const auto& entry : fs::directory_iterator(scene)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("images", 0) == 0 && !fs::exists(fs::path(out) / name)) {
      fs::create_directory_symlink(fs::absolute(entry.path()), fs::path(out) / name);
    }
  }
  std::printf("perturbed %zu training views of %zu by %.2f deg and %.3f x spread (%.4f units)\n",
              poses.size() - (poses.size() + kHoldout - 1) / kHoldout, poses.size(), degrees, fraction,
              fraction * spread);
  return 0;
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
  std::printf("{%s}\n", CameraSetDifferenceJson(CompareCameraSets(estimate, reference)).c_str());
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "camera_poses: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: camera_poses perturb SCENE OUT [DEG] [FRACTION] [SEED]\n"
                       "       camera_poses compare ESTIMATE.npy REFERENCE.npy\n");
  return 2;
}
