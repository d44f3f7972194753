#include "nerf/scene_setup.h"

#include <Eigen/Dense>
#include <algorithm>
#include <limits>

#include "util/error.h"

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
  // sometimes places one photo far from the rest (bonsai: one camera at 3.9x the median), and
  // scaling by it would shrink the subject in the hash grid (-1 dB held-out). Cameras left out sit
  // in the contracted region, where their rays are sampled as well.
  std::vector<double> distances;
  for (const Eigen::Matrix4d& pose : *poses) {
    const Eigen::Vector3d centre = normalised_from_world_rotation * (pose.block<3, 1>(0, 3) - focus);
    distances.push_back(centre.lpNorm<Eigen::Infinity>());
  }
  std::vector<double> sorted = distances;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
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

PreparedScene PrepareScene(const Scene& scene, const SceneSetupOptions& options) {
  options.Check();
  CheckInput(!scene.views.empty(), scene.source, "scene has no views");
  PreparedScene prepared;
  prepared.kind = scene.kind;
  const bool synthetic = scene.kind == SceneKind::kSynthetic;

  // Background.
  prepared.has_alpha = scene.has_alpha;
  prepared.white_background = options.white_background == Toggle::kAuto
                                  ? scene.has_alpha
                                  : options.white_background == Toggle::kOn;
  prepared.choices.push_back(
      {"white_background", prepared.white_background ? "on" : "off",
       options.white_background != Toggle::kAuto
           ? "set by option"
           : (scene.has_alpha ? "images are RGBA: composite on white"
                              : "images are opaque RGB: no background to choose")});

  // Poses and bounds.
  double min_bound = std::numeric_limits<double>::infinity(), max_bound = 0.0;
  for (const View& view : scene.views) {
    min_bound = std::min(min_bound, view.near);
    max_bound = std::max(max_bound, view.far);
  }
  std::vector<Eigen::Matrix4d> poses;
  for (const View& view : scene.views) poses.push_back(view.world_from_cam);
  const bool forward_facing = scene.kind == SceneKind::kForwardFacing;
  prepared.space.ndc = options.ndc == Toggle::kAuto ? forward_facing : options.ndc == Toggle::kOn;
  const bool surround = scene.kind == SceneKind::k360 && !scene.has_alpha;
  prepared.space.contracted =
      !prepared.space.ndc && (options.contract == Toggle::kAuto ? surround : options.contract == Toggle::kOn);
  if (prepared.space.contracted) {
    NormaliseUnbounded(&poses, &prepared);
    min_bound *= prepared.scale;
    max_bound *= prepared.scale;
  } else if (!synthetic) {
    prepared.scale = 1.0 / (min_bound * options.bd_factor);
    for (Eigen::Matrix4d& pose : poses) pose.block<3, 1>(0, 3) *= prepared.scale;
    min_bound *= prepared.scale;
    max_bound *= prepared.scale;
    if (options.recenter) {
      prepared.normalized_from_world = AveragePose(poses).inverse();
      for (Eigen::Matrix4d& pose : poses) pose = prepared.normalized_from_world * pose;
    }
    prepared.choices.push_back({"normalisation", "scale + recenter",
                                StrCat("real capture: nearest bound scaled to ",
                                       1.0 / options.bd_factor, ", poses centred on their mean")});
  }
  prepared.min_bound = min_bound;
  prepared.max_bound = max_bound;

  // Ray space.
  if (prepared.space.ndc) {
    const PinholeCamera& camera = scene.views.front().camera;
    prepared.space.near = 0.0;
    prepared.space.far = 1.0;
    prepared.space.ndc_width = camera.width;
    prepared.space.ndc_height = camera.height;
    prepared.space.ndc_fx = camera.fx;
    prepared.space.ndc_fy = camera.fy;
    prepared.space.ndc_near = 1.0;
  } else if (prepared.space.contracted) {
    prepared.space.near = kUnboundedNear;
    prepared.space.far = std::numeric_limits<double>::infinity();
  } else if (synthetic) {
    prepared.space.near = scene.near;
    prepared.space.far = scene.far;
  } else {
    prepared.space.near = 0.9 * min_bound;
    prepared.space.far = max_bound;
  }
  // One choice for the ray space: NDC, a bounded box, or the contracted unbounded space.
  std::string space_reason;
  if (options.ndc != Toggle::kAuto || (!prepared.space.ndc && options.contract != Toggle::kAuto)) {
    space_reason = "set by option";
  } else if (prepared.space.ndc) {
    space_reason = "cameras are forward-facing: unbounded depth maps to [0, 1]";
  } else if (prepared.space.contracted) {
    space_reason = "cameras surround the subject and the photos have a background all around: the unit cube "
                   "around the subject is kept, everything beyond it out to infinity is contracted into the "
                   "cube of radius 2";
  } else {
    space_reason = StrCat(scene.has_alpha ? "RGBA images: nothing exists outside the subject"
                                          : StrCat(SceneKindName(scene.kind), " scene"),
                          ": sample depth in [", prepared.space.near, ", ", prepared.space.far, "]");
  }
  prepared.choices.push_back(
      {"space", prepared.space.ndc ? "ndc" : prepared.space.contracted ? "contracted 360" : "box", space_reason});

  // Views with the background applied.
  for (size_t i = 0; i < scene.views.size(); ++i) {
    const View& view = scene.views[i];
    PreparedView out;
    out.name = view.name;
    out.split = view.split;
    out.camera = view.camera;
    out.world_from_cam = poses[i];
    if (!view.image.pixels.empty()) {
      const Image& image = view.image;
      out.rgb = Image(image.width, image.height, 3);
      const size_t n = static_cast<size_t>(image.width) * image.height;
      if (image.channels == 4) out.alpha.resize(n);
      for (size_t p = 0; p < n; ++p) {
        const float alpha = image.channels == 4 ? image.pixels[4 * p + 3] : 1.0f;
        if (image.channels == 4) out.alpha[p] = alpha;
        for (int c = 0; c < 3; ++c) {
          const float colour = image.pixels[image.channels * p + c];
          out.rgb.pixels[3 * p + c] =
              colour * alpha + (prepared.white_background ? 1.0f - alpha : 0.0f);
        }
      }
    }
    prepared.views.push_back(std::move(out));
  }
  return prepared;
}

}  // namespace nerf
