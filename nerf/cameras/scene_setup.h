// From a loaded Scene to what NeRF trains on: normalised poses, target colours with the background
// applied, and the ray space (NDC or a depth range). Every choice is recorded with its reason.
//
// Forward-facing (LLFF) scenes follow nerf-pytorch's load_llff_data: scale so that the nearest bound
// becomes 1 / bd_factor, re-centre on the average pose, then NDC rays (near 0, far 1). Without NDC:
// near = 0.9 * min bound, far = max bound. Synthetic scenes keep their poses and bounds (2, 6).
// 360 captures with a background (contracted space): centred on the subject (the point nearest to
// all optical axes), turned so that the up axis (the normal of the plane the camera centres lie in,
// or the cameras' mean up) is +z and the camera centres' main axis is +x, scaled so that the
// farthest camera sits on the unit cube (max norm 1; strays beyond twice the median distance are
// left out of that rule); rays from near = 0.05 to infinity.
#ifndef NERF_CAMERAS_SCENE_SETUP_H_
#define NERF_CAMERAS_SCENE_SETUP_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <string>
#include <vector>

#include "datasets/scene.h"
#include "nerf/cameras/rays.h"

namespace nerf {

enum class Toggle { kAuto, kOn, kOff };
Toggle ParseToggle(const std::string& text, const std::string& option_name);
const char* ToggleName(Toggle toggle);

struct SceneSetupOptions {
  Toggle ndc = Toggle::kAuto;               // auto: NDC exactly for forward-facing scenes
  // auto: a contracted unbounded space exactly for 360 captures of opaque photos (a background all
  // around); otherwise a bounded box.
  Toggle contract = Toggle::kAuto;
  Toggle white_background = Toggle::kAuto;  // auto: on exactly for RGBA images
  double bd_factor = 0.75;                  // LLFF: nearest bound becomes 1 / bd_factor
  bool recenter = true;                     // LLFF: re-centre poses on their average
  void Check() const;                       // throws InputError
};

struct PreparedView {
  std::string name;
  Split split = Split::kTrain;
  PinholeCamera camera;
  Eigen::Matrix4d world_from_cam;  // normalised
  Image rgb;                       // 3 channels, background applied
  std::vector<float> alpha;        // per pixel for RGBA data (empty otherwise)
};

struct SetupChoice {
  std::string name;    // e.g. "ndc"
  std::string value;   // e.g. "on"
  std::string reason;  // e.g. "cameras are forward-facing"
};

struct PreparedScene {
  SceneKind kind = SceneKind::kForwardFacing;
  RaySpace space;
  bool white_background = false;
  bool has_alpha = false;  // RGBA images: PreparedView::alpha holds each pixel's alpha
  // x_normalised = scale * (normalised_from_world * x_world): what the normalisation did.
  Eigen::Matrix4d normalized_from_world = Eigen::Matrix4d::Identity();
  double scale = 1.0;
  double min_bound = 0.0, max_bound = 0.0;  // depth bounds after scaling
  std::vector<PreparedView> views;
  std::vector<SetupChoice> choices;

  std::vector<int> ViewsInSplit(Split split) const;
};

// A camera-to-world pose (our convention) as LLFF's viewmatrix builds it: z = the backwards axis,
// x = up x z, y = z x x, centre at `position`.
Eigen::Matrix4d ViewMatrix(const Eigen::Vector3d& backwards, const Eigen::Vector3d& up,
                           const Eigen::Vector3d& position);

// The average camera (nerf-pytorch's poses_avg): mean centre, mean backwards axis, mean up axis.
Eigen::Matrix4d AveragePose(const std::vector<Eigen::Matrix4d>& world_from_cams);

PreparedScene PrepareScene(const Scene& scene, const SceneSetupOptions& options);

// The up direction of a set of cameras (world_from_cam): the normal of the plane their centres lie
// in, signed to agree with their mean up axis, when the centres are spread in a plane (the smallest
// spread under half the middle one); otherwise the mean up axis.
// *from_plane (if given) says which.
Eigen::Vector3d CameraUpDirection(const std::vector<Eigen::Matrix4d>& world_from_cams,
                                  bool* from_plane = nullptr);

// The point nearest (least squares) to every camera's optical axis: what the cameras look at.
Eigen::Vector3d FocusPoint(const PreparedScene& scene);

}  // namespace nerf

#endif  // NERF_CAMERAS_SCENE_SETUP_H_
