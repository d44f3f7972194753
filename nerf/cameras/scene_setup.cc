#include "nerf/cameras/scene_setup.h"

#include <Eigen/Dense>
#include <algorithm>
#include <limits>

#include "util/error.h"
#include "util/median.h"

namespace nerf {

Toggle ParseToggle(const std::string& text, const std::string& option_name) {
  if (text == "auto") return Toggle::kAuto;
  if (text == "on" || text == "true") return Toggle::kOn;
  if (text == "off" || text == "false") return Toggle::kOff;
  throw InputError(StrCat(option_name, ": expected auto, on or off, got '", text, "'"));
}

const char* ToggleName(Toggle toggle) {
  switch (toggle) {
    case Toggle::kAuto: return "auto";
    case Toggle::kOn: return "on";
    case Toggle::kOff: return "off";
  }
  return "?";
}

void SceneSetupOptions::Check() const {
  if (!(bd_factor > 0)) throw InputError(StrCat("bd_factor must be > 0, got ", bd_factor));
}

std::vector<int> PreparedScene::ViewsInSplit(Split split) const {
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    if (views[i].split == split) out.push_back(i);
  }
  return out;
}

Eigen::Matrix4d AveragePose(const std::vector<Eigen::Matrix4d>& world_from_cams) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), backwards = Eigen::Vector3d::Zero(),
                  up = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) {
    centre += pose.block<3, 1>(0, 3);
    backwards += pose.block<3, 1>(0, 2);
    up += pose.block<3, 1>(0, 1);
  }
  centre /= static_cast<double>(world_from_cams.size());
  return ViewMatrix(backwards, up, centre);
}

Eigen::Matrix4d ViewMatrix(const Eigen::Vector3d& backwards, const Eigen::Vector3d& up,
                           const Eigen::Vector3d& position) {
  const Eigen::Vector3d z = backwards.normalized();
  const Eigen::Vector3d x = up.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x).normalized();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = x;
  m.block<3, 1>(0, 1) = y;
  m.block<3, 1>(0, 2) = z;
  m.block<3, 1>(0, 3) = position;
  return m;
}

namespace {

Eigen::Vector3d FocusPointOf(const std::vector<Eigen::Matrix4d>& world_from_cams) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) {
    const Eigen::Vector3d forward = -pose.block<3, 1>(0, 2).normalized();
    const Eigen::Matrix3d projector = Eigen::Matrix3d::Identity() - forward * forward.transpose();
    a += projector;
    b += projector * pose.block<3, 1>(0, 3);
  }
  return a.ldlt().solve(b);
}

// Spread of the camera centres: eigenvalues (ascending) and eigenvectors of their covariance.
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> CentreSpread(const std::vector<Eigen::Matrix4d>& world_from_cams) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) mean += pose.block<3, 1>(0, 3);
  mean /= static_cast<double>(world_from_cams.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) {
    const Eigen::Vector3d d = pose.block<3, 1>(0, 3) - mean;
    covariance += d * d.transpose();
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance);
}

}  // namespace

Eigen::Vector3d FocusPoint(const PreparedScene& scene) {
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  return FocusPointOf(poses);
}

Eigen::Vector3d CameraUpDirection(const std::vector<Eigen::Matrix4d>& world_from_cams, bool* from_plane) {
  Eigen::Vector3d mean_up = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : world_from_cams) mean_up += pose.block<3, 1>(0, 1).normalized();
  mean_up.normalize();
  const auto spread = CentreSpread(world_from_cams);
  const bool planar = spread.eigenvalues()(0) < 0.5 * spread.eigenvalues()(1);
  if (from_plane) *from_plane = planar;
  if (planar) {
    const Eigen::Vector3d normal = spread.eigenvectors().col(0);
    return normal.dot(mean_up) < 0 ? Eigen::Vector3d(-normal) : normal;
  }
  return mean_up;
}

namespace {

// Near distance of unbounded scenes, in the normalised units (the farthest camera at 1).
constexpr double kUnboundedNear = 0.05;

// Centre on the subject, up axis to +z, farthest camera on the unit cube (see the header).
void NormaliseUnbounded(std::vector<Eigen::Matrix4d>* poses, PreparedScene* prepared) {
  const Eigen::Vector3d focus = FocusPointOf(*poses);
  bool up_from_plane = false;
  const Eigen::Vector3d up = CameraUpDirection(*poses, &up_from_plane);
  // +x along the camera centres' widest spread, made horizontal.
  Eigen::Vector3d x = CentreSpread(*poses).eigenvectors().col(2);
  x = (x - x.dot(up) * up);
  if (x.norm() < 1e-6) x = up.unitOrthogonal();
  x.normalize();
  Eigen::Matrix3d normalised_from_world_rotation;
  normalised_from_world_rotation.row(0) = x.transpose();
  normalised_from_world_rotation.row(1) = up.cross(x).transpose();
  normalised_from_world_rotation.row(2) = up.transpose();
  // The farthest camera, leaving out cameras more than twice the median distance away: COLMAP
  // sometimes places one photo far from the rest, and scaling by it would shrink the subject in the
  // hash grid (docs/EVIDENCE.md). Cameras left out sit in the contracted region, where their rays
  // are sampled as well.
  std::vector<double> distances;
  for (const Eigen::Matrix4d& pose : *poses) {
    const Eigen::Vector3d centre = normalised_from_world_rotation * (pose.block<3, 1>(0, 3) - focus);
    distances.push_back(centre.lpNorm<Eigen::Infinity>());
  }
  const double median = UpperMedian(distances);
  double farthest = 0;
  int outliers = 0;
  for (double d : distances) {
    if (d <= 2 * median) {
      farthest = std::max(farthest, d);
    } else {
      ++outliers;
    }
  }
  CheckInput(farthest > 0, "scene", "all cameras sit at the point they look at; cannot normalise the scene");
  prepared->scale = 1.0 / farthest;
  // x_normalised = normalized_from_world * (scale * x_world), as for the LLFF normalisation.
  prepared->normalized_from_world = Eigen::Matrix4d::Identity();
  prepared->normalized_from_world.block<3, 3>(0, 0) = normalised_from_world_rotation;
  prepared->normalized_from_world.block<3, 1>(0, 3) = -normalised_from_world_rotation * (prepared->scale * focus);
  for (Eigen::Matrix4d& pose : *poses) {
    pose.block<3, 1>(0, 3) *= prepared->scale;
    pose = prepared->normalized_from_world * pose;
  }
  prepared->choices.push_back(
      {"normalisation", "subject-centred",
       StrCat("centre: the point nearest to all optical axes; up: ",
              up_from_plane ? "normal of the camera centres' plane; " : "the cameras' mean up; ",
              "scale: farthest camera at 1 (", farthest, " units of the input",
              outliers > 0 ? StrCat("; ", outliers, " camera(s) beyond twice the median distance left out") : "",
              ")")});
}

}  // namespace

namespace {

void ChooseBackground(const Scene& scene, const SceneSetupOptions& options, PreparedScene* prepared) {
  prepared->has_alpha = scene.has_alpha;
  prepared->white_background =
      options.white_background == Toggle::kAuto ? scene.has_alpha : options.white_background == Toggle::kOn;
  prepared->choices.push_back(
      {"white_background", prepared->white_background ? "on" : "off",
       options.white_background != Toggle::kAuto
           ? "set by option"
           : (scene.has_alpha ? "images are RGBA: composite on white" : "images are opaque RGB: no background to choose")});
}

// NDC for forward-facing captures, the contracted space for 360 captures with a background, a box
// otherwise (each unless an option says otherwise).
void ChooseSpace(const Scene& scene, const SceneSetupOptions& options, PreparedScene* prepared) {
  prepared->space.ndc =
      options.ndc == Toggle::kAuto ? scene.kind == SceneKind::kForwardFacing : options.ndc == Toggle::kOn;
  const bool surround = scene.kind == SceneKind::k360 && !scene.has_alpha;
  prepared->space.contracted =
      !prepared->space.ndc && (options.contract == Toggle::kAuto ? surround : options.contract == Toggle::kOn);
}

// The world_from_cam of every view in the normalised world, and the scene's bounds there.
std::vector<Eigen::Matrix4d> NormalisePoses(const Scene& scene, const SceneSetupOptions& options,
                                            PreparedScene* prepared) {
  double min_bound = std::numeric_limits<double>::infinity(), max_bound = 0.0;
  for (const View& view : scene.views) {
    min_bound = std::min(min_bound, view.near);
    max_bound = std::max(max_bound, view.far);
  }
  std::vector<Eigen::Matrix4d> poses;
  for (const View& view : scene.views) poses.push_back(view.world_from_cam);
  if (prepared->space.contracted) {
    NormaliseUnbounded(&poses, prepared);
    min_bound *= prepared->scale;
    max_bound *= prepared->scale;
  } else if (scene.kind != SceneKind::kSynthetic) {
    prepared->scale = 1.0 / (min_bound * options.bd_factor);
    for (Eigen::Matrix4d& pose : poses) pose.block<3, 1>(0, 3) *= prepared->scale;
    min_bound *= prepared->scale;
    max_bound *= prepared->scale;
    if (options.recenter) {
      prepared->normalized_from_world = AveragePose(poses).inverse();
      for (Eigen::Matrix4d& pose : poses) pose = prepared->normalized_from_world * pose;
    }
    prepared->choices.push_back({"normalisation", "scale + recenter",
                                 StrCat("real capture: nearest bound scaled to ", 1.0 / options.bd_factor,
                                        ", poses centred on their mean")});
  }
  prepared->min_bound = min_bound;
  prepared->max_bound = max_bound;
  return poses;
}

// The rays' depth range (and NDC's camera) in the chosen space, and the choice's line.
void SetRaySpace(const Scene& scene, const SceneSetupOptions& options, PreparedScene* prepared) {
  RaySpace& space = prepared->space;
  if (space.ndc) {
    space = NdcSpaceOf(scene.views.front().camera);
  } else if (space.contracted) {
    space.near = kUnboundedNear;
    space.far = std::numeric_limits<double>::infinity();
  } else if (scene.kind == SceneKind::kSynthetic) {
    space.near = scene.near;
    space.far = scene.far;
  } else {
    space.near = 0.9 * prepared->min_bound;
    space.far = prepared->max_bound;
  }
  std::string reason;
  if (options.ndc != Toggle::kAuto || (!space.ndc && options.contract != Toggle::kAuto)) {
    reason = "set by option";
  } else if (space.ndc) {
    reason = "cameras are forward-facing: unbounded depth maps to [0, 1]";
  } else if (space.contracted) {
    reason = "cameras surround the subject and the photos have a background all around: the unit cube "
             "around the subject is kept, everything beyond it out to infinity is contracted into the "
             "cube of radius 2";
  } else {
    reason = StrCat(scene.has_alpha ? "RGBA images: nothing exists outside the subject"
                                    : StrCat(SceneKindName(scene.kind), " scene"),
                    ": sample depth in [", space.near, ", ", space.far, "]");
  }
  prepared->choices.push_back({"space", space.ndc ? "ndc" : space.contracted ? "contracted 360" : "box", reason});
}

// The view with its pose in the normalised world and its image composited on the background
// (RGBA: the alpha kept beside it).
PreparedView PrepareView(const View& view, const Eigen::Matrix4d& world_from_cam, bool white_background) {
  PreparedView out;
  out.name = view.name;
  out.split = view.split;
  out.camera = view.camera;
  out.world_from_cam = world_from_cam;
  if (view.image.pixels.empty()) return out;
  const Image& image = view.image;
  out.rgb = Image(image.width, image.height, 3);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (image.channels == 4) out.alpha.resize(n);
  for (size_t p = 0; p < n; ++p) {
    const float alpha = image.channels == 4 ? image.pixels[4 * p + 3] : 1.0f;
    if (image.channels == 4) out.alpha[p] = alpha;
    for (int c = 0; c < 3; ++c) {
      const float colour = image.pixels[image.channels * p + c];
      out.rgb.pixels[3 * p + c] = colour * alpha + (white_background ? 1.0f - alpha : 0.0f);
    }
  }
  return out;
}

}  // namespace

PreparedScene PrepareScene(const Scene& scene, const SceneSetupOptions& options) {
  options.Check();
  CheckInput(!scene.views.empty(), scene.source, "scene has no views");
  PreparedScene prepared;
  prepared.kind = scene.kind;
  ChooseBackground(scene, options, &prepared);
  ChooseSpace(scene, options, &prepared);
  const std::vector<Eigen::Matrix4d> poses = NormalisePoses(scene, options, &prepared);
  SetRaySpace(scene, options, &prepared);
  for (size_t i = 0; i < scene.views.size(); ++i) {
    prepared.views.push_back(PrepareView(scene.views[i], poses[i], prepared.white_background));
  }
  return prepared;
}

}  // namespace nerf
