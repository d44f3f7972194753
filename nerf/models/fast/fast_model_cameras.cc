// FastModel's side of camera refinement (its part: nerf/models/fast/camera_refiner.h): the rule
// that turns it on, the cameras it reports, the field's restart, and the fitting of one held-out
// camera with the field frozen.
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "nerf/models/fast/fast_model.h"
#include "util/error.h"

namespace nerf {

bool RefinesCameras(const FastModelConfig& config, const PreparedScene& scene, std::string* reason) {
  const Toggle toggle = ParseToggle(config.refine_cameras, "fast.refine_cameras");
  auto say = [reason](const char* why) {
    if (reason) *reason = why;
  };
  if (scene.ViewsInSplit(Split::kTrain).empty()) {
    say("no training views");
    return false;
  }
  if (toggle != Toggle::kAuto) {
    say("set by fast.refine_cameras");
    return toggle == Toggle::kOn;
  }
  if (scene.kind == SceneKind::kSynthetic) {
    say("synthetic scene: its cameras are exact");
    return false;
  }
  // Refinement pays on poor poses; on good ones, held from the good-poses check on, it gained
  // nothing and cost up to 0.1 dB (docs/EVIDENCE.md). No benchmark has shown the pipeline's own
  // COLMAP poses to need it, so auto keeps the poses.
  say("off unless asked (fast.refine_cameras on): it gains nothing on good poses and pays on poor ones");
  return false;
}

RayCameras FastModel::LastRayCameras() const {
  RayCameras sources;
  const int n = step_.samples.n_rays();
  sources.view.assign(step_.batch.views.begin(), step_.batch.views.begin() + n);
  sources.pixel.assign(step_.batch.pixels.begin(), step_.batch.pixels.begin() + 2 * n);
  sources.camera.resize(n);
  for (int r = 0; r < n; ++r) sources.camera[r] = cameras_ ? cameras_->slot_of_view(sources.view[r]) : -1;
  return sources;
}

bool FastModel::CameraBackward(FastCameraRefiner* refiner) {
  const int n_rays = std::min(step_.samples.n_rays(), config_.cameras.max_rays);  // see CameraRefinementOptions
  return refiner->Backward(step_.batch, step_.samples, n_rays, sampler_.box(), field_.layout.grid(), params_.data(),
                           step_.d_features.data(), step_.d_sh.data());
}

bool FastModel::RefinedCameras(std::vector<Eigen::Matrix4d>* world_from_cams, double* focal_scale) const {
  if (!cameras_) return false;
  const CameraCorrections& corrections = cameras_->corrections();
  world_from_cams->clear();
  for (size_t v = 0; v < scene_->views.size(); ++v) {
    const Eigen::Matrix4d& pose = scene_->views[v].world_from_cam;
    const int slot = cameras_->slot_of_view(static_cast<int>(v));
    if (slot < 0) {
      world_from_cams->push_back(pose);
      continue;
    }
    double p[kCameraParams];
    corrections.CameraParams(slot, p);
    world_from_cams->push_back(CorrectedPose(pose, p));
  }
  *focal_scale = std::exp(corrections.focal_log_scale());
  return true;
}

void FastModel::RestartField() {
  // The cameras keep their corrections and optimiser; every ray takes the corrections from now on,
  // and they are refined again from the new field's start_step, once it is worth their gradient.
  InitializeFastField(field_.layout, config_.seed, params_.data());
  adam_.Reset();
  sampler_.Reset();
  loop_.batch_rays = config_.initial_batch_rays;
  DropRenderOccupancy();
}

Eigen::Matrix4d FastModel::FitViewPose(int view, int steps) {
  CheckInput(view >= 0 && view < static_cast<int>(scene_->views.size()), "FitViewPose", "no view ", view);
  CameraRefinementOptions options = config_.cameras;
  options.start_step = 0;
  options.refine_focal = false;   // the focal scale is the training views', shared
  options.final_lr_factor = 0.1;  // the step falls tenfold over the fit
  options.rays_per_camera = 1;    // an Adam step every step: one camera, all of a step's rays
  options.warmup_updates = 0;     // the field is final: its gradient means something from the first step
  std::vector<int> own_slot(scene_->views.size(), -1);
  own_slot[view] = 0;
  FastCameraRefiner fit(options, scene_, std::move(own_slot));
  CameraCorrections& fitted = fit.corrections();
  if (cameras_) fitted.params().back() = cameras_->corrections().params().back();
  // This view's rays only, with the field, the occupancy grid and the step count left as they are.
  FastRaySource own_rays = FastRaySource::OfView(config_, scene_, view);
  std::swap(rays_, own_rays);
  const int saved_rays = loop_.batch_rays;
  loop_.batch_rays = config_.pose_fit_rays;
  for (int k = 0; k < steps; ++k) {
    DrawRays();
    fit.CorrectRays(&step_.batch);
    MarchSamples(loop_.batch_rays);
    double encode_seconds = 0;
    EncodeVisibleSamples(&encode_seconds);
    SetDistortionTerm(false);
    LossAndMlpBackward(/*with_view_gradient=*/true, /*with_param_gradient=*/false);
    if (!CameraBackward(&fit)) break;
    fitted.Step(static_cast<double>(k) / steps, std::min(step_.samples.n_rays(), options.max_rays));
  }
  std::swap(rays_, own_rays);
  loop_.batch_rays = saved_rays;
  double p[kCameraParams];
  fitted.CameraParams(0, p);
  return CorrectedPose(scene_->views[view].world_from_cam, p);
}

}  // namespace nerf
