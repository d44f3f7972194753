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

Eigen::Vector3d FocusPoint(const PreparedScene& scene) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const PreparedView& view : scene.views) {
    const Eigen::Vector3d forward = -view.world_from_cam.block<3, 1>(0, 2).normalized();
    const Eigen::Matrix3d projector = Eigen::Matrix3d::Identity() - forward * forward.transpose();
    a += projector;
    b += projector * view.world_from_cam.block<3, 1>(0, 3);
  }
  return a.ldlt().solve(b);
}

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
  if (!synthetic) {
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
  const bool forward_facing = scene.kind == SceneKind::kForwardFacing;
  prepared.space.ndc = options.ndc == Toggle::kAuto ? forward_facing : options.ndc == Toggle::kOn;
  if (prepared.space.ndc) {
    const PinholeCamera& camera = scene.views.front().camera;
    prepared.space.near = 0.0;
    prepared.space.far = 1.0;
    prepared.space.ndc_width = camera.width;
    prepared.space.ndc_height = camera.height;
    prepared.space.ndc_fx = camera.fx;
    prepared.space.ndc_fy = camera.fy;
    prepared.space.ndc_near = 1.0;
  } else if (synthetic) {
    prepared.space.near = scene.near;
    prepared.space.far = scene.far;
  } else {
    prepared.space.near = 0.9 * min_bound;
    prepared.space.far = max_bound;
  }
  prepared.choices.push_back(
      {"ndc", prepared.space.ndc ? "on" : "off",
       options.ndc != Toggle::kAuto
           ? "set by option"
           : (forward_facing ? "cameras are forward-facing: unbounded depth maps to [0, 1]"
                             : StrCat(SceneKindName(scene.kind), " scene: sample depth in [",
                                      prepared.space.near, ", ", prepared.space.far, "]"))});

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
