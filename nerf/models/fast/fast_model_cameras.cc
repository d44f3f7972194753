// FastModel's camera refinement (nerf/cameras/camera_refinement.h, nerf/models/fast/camera_gradient.h): the rule that
// turns it on, the corrected rays of a step, the cameras' reverse pass, and the fitting of one
// held-out camera with the field frozen.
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
  const int n = samples_.n_rays();
  sources.view.assign(batch_.views.begin(), batch_.views.begin() + n);
  sources.pixel.assign(batch_.pixels.begin(), batch_.pixels.begin() + 2 * n);
  sources.camera.resize(n);
  for (int r = 0; r < n; ++r) sources.camera[r] = camera_of_view_.empty() ? -1 : camera_of_view_[sources.view[r]];
  return sources;
}

void FastModel::CorrectRays(const CameraCorrections& cameras) {
  const int n = static_cast<int>(batch_.rays.size());
#pragma omp parallel for schedule(static)
  for (int r = 0; r < n; ++r) {
    const int slot = camera_of_view_[batch_.views[r]];
    if (slot < 0) continue;
    const PreparedView& view = scene_->views[batch_.views[r]];
    double p[kCameraParams];
    cameras.CameraParams(slot, p);
    batch_.rays[r] = CorrectedCameraRay(view.camera, view.world_from_cam, batch_.pixels[2 * r],
                                        batch_.pixels[2 * r + 1], scene_->space, p);
  }
}

bool FastModel::CameraBackward(CameraCorrections* cameras) {
  const FastSamples& s = samples_;
  const int n_rays = std::min(s.n_rays(), config_.cameras.max_rays);  // see CameraRefinementOptions
  const size_t total = s.offsets[n_rays];
  const int dims = layout_.grid().config().output_dims();
  d_positions_.assign(3 * total, 0.0f);
  thread_camera_grads_.resize(threads_.size());
#pragma omp parallel
  {
    // d L / d positions: each thread its own samples, all levels.
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
    const size_t first = total * thread / n_threads, last = total * (thread + 1) / n_threads;
    layout_.grid().PositionBackward(params_.data(), &s.positions[3 * first], last - first, &d_features_[dims * first],
                                    &d_positions_[3 * first]);
#pragma omp barrier
    std::vector<double>& grads = thread_camera_grads_[thread];
    grads.assign(cameras->n_params(), 0.0);
#pragma omp for schedule(dynamic, 64)
    for (int r = 0; r < n_rays; ++r) {
      const int slot = camera_of_view_[batch_.views[r]];
      if (slot < 0 || s.counts[r] == 0) continue;
      float d_ray[6];
      RayGradientFromSamples(batch_.rays[r], &s.t[s.offsets[r]], s.counts[r], box_, &d_positions_[3 * s.offsets[r]],
                             d_ray);
      double g[kCorrectedRayOutputs], p[kCameraParams], d_p[kCameraParams];
      for (int k = 0; k < 6; ++k) g[k] = d_ray[k];
      for (int k = 0; k < SphericalHarmonics4::kOutputs; ++k) g[6 + k] = d_sh_[SphericalHarmonics4::kOutputs * r + k];
      cameras->CameraParams(slot, p);
      const PreparedView& view = scene_->views[batch_.views[r]];
      CameraGradientOfRay(view.camera, view.world_from_cam, batch_.pixels[2 * r], batch_.pixels[2 * r + 1],
                          scene_->space, p, g, d_p);
      for (int k = 0; k < 6; ++k) grads[6 * slot + k] += d_p[k];
      grads.back() += d_p[6];
    }
  }
  cameras->ZeroGradient();
  for (const std::vector<double>& grads : thread_camera_grads_) cameras->AddFlatGradient(grads.data());
  return cameras->GradientIsFinite();
}

bool FastModel::RefinedCameras(std::vector<Eigen::Matrix4d>* world_from_cams, double* focal_scale) const {
  if (!cameras_) return false;
  world_from_cams->clear();
  for (size_t v = 0; v < scene_->views.size(); ++v) {
    const Eigen::Matrix4d& pose = scene_->views[v].world_from_cam;
    if (camera_of_view_[v] < 0) {
      world_from_cams->push_back(pose);
      continue;
    }
    double p[kCameraParams];
    cameras_->CameraParams(camera_of_view_[v], p);
    world_from_cams->push_back(CorrectedPose(pose, p));
  }
  *focal_scale = std::exp(cameras_->focal_log_scale());
  return true;
}

bool FastModel::FieldRestartDue(double correction_deg) {
  constexpr int kWindowSteps = 100;
  constexpr double kSettledGrowth = 0.05;  // of the correction, over one window
  const CameraRefinementOptions& options = config_.cameras;
  if (steps_before_restart_ > 0 || options.restart_field_deg <= 0 || run_progress_ >= options.restart_before) {
    return false;
  }
  if (adam_.step() % kWindowSteps != 0) return false;
  const double previous = window_correction_deg_;
  window_correction_deg_ = correction_deg;
  return correction_deg >= options.restart_field_deg && correction_deg - previous < kSettledGrowth * correction_deg;
}

bool FastModel::GoodPosesResetDue(double correction_deg) const {
  const CameraRefinementOptions& options = config_.cameras;
  return steps_before_restart_ == 0 && options.good_poses_check_step > options.start_step &&
         adam_.step() == options.good_poses_check_step && correction_deg < options.good_poses_deg;
}

bool FastModel::CamerasHeldForGoodPoses() const {
  const int resume = config_.cameras.good_poses_resume_step;
  return good_poses_reset_ && steps_before_restart_ == 0 && (resume == 0 || adam_.step() < resume);
}

void FastModel::RestartField(double correction_deg) {
  steps_before_restart_ = adam_.step();
  restart_progress_ = run_progress_;
  restart_correction_deg_ = correction_deg;
  // A new field, optimiser and occupancy grid, as at the start of training. The cameras keep their
  // corrections and optimiser; every ray takes the corrections from now on, and they are refined
  // again from the new field's start_step, once it is worth their gradient.
  InitializeFastField(layout_, config_.seed, params_.data());
  adam_.Reset();
  occupancy_.Reset();
  occupancy_updates_ = 0;
  batch_rays_ = config_.initial_batch_rays;
  DropRenderOccupancy();
}

double FastModel::FieldProgress() const {
  if (steps_before_restart_ == 0) return run_progress_;
  return std::clamp((run_progress_ - restart_progress_) / std::max(1e-9, 1.0 - restart_progress_), 0.0, 1.0);
}

Eigen::Matrix4d FastModel::FitViewPose(int view, int steps) {
  CheckInput(view >= 0 && view < static_cast<int>(scene_->views.size()), "FitViewPose", "no view ", view);
  CameraRefinementOptions options = config_.cameras;
  options.start_step = 0;
  options.refine_focal = false;  // the focal scale is the training views', shared
  options.final_lr_factor = 0.1;  // the step falls tenfold over the fit
  options.rays_per_camera = 1;    // an Adam step every step: one camera, all of a step's rays
  options.warmup_updates = 0;     // the field is final: its gradient means something from the first step
  CameraCorrections fitted(1, options);
  if (cameras_) fitted.params().back() = cameras_->params().back();
  // This view's rays only, with the field, the occupancy grid and the step count left as they are.
  std::unique_ptr<RayBatchSampler> own_sampler =
      std::make_unique<RayBatchSampler>(scene_, RayBatchOptions{false, 0, 0.5, config_.seed + 1, {view}});
  std::swap(sampler_, own_sampler);
  std::unique_ptr<ErrorMapSampler> no_error_sampler;  // the training views' map stays out of the fit
  std::swap(error_sampler_, no_error_sampler);
  std::vector<int> own_slots(scene_->views.size(), -1);
  own_slots[view] = 0;
  std::swap(camera_of_view_, own_slots);
  const int saved_rays = batch_rays_;
  batch_rays_ = config_.pose_fit_rays;
  for (int k = 0; k < steps; ++k) {
    DrawRays();
    CorrectRays(fitted);
    MarchSamples(batch_rays_);
    double encode_seconds = 0;
    EncodeVisibleSamples(&encode_seconds);
    SetDistortionTerm(false);
    LossAndMlpBackward(/*with_view_gradient=*/true, /*with_param_gradient=*/false);
    if (!CameraBackward(&fitted)) break;
    fitted.Step(static_cast<double>(k) / steps, std::min(samples_.n_rays(), options.max_rays));
  }
  std::swap(sampler_, own_sampler);
  std::swap(error_sampler_, no_error_sampler);
  std::swap(camera_of_view_, own_slots);
  batch_rays_ = saved_rays;
  double p[kCameraParams];
  fitted.CameraParams(0, p);
  return CorrectedPose(scene_->views[view].world_from_cam, p);
}

void FastModel::SettleCameras(StepStats* stats) {
  if (FieldRestartDue(stats->camera_correction_deg)) {
    RestartField(stats->camera_correction_deg);
    stats->event = StrCat("the cameras moved ", stats->camera_correction_deg,
                          " deg on average and settled: the field starts over on the corrected poses "
                          "(fast.cameras.restart_field_deg)");
  } else if (GoodPosesResetDue(stats->camera_correction_deg)) {
    cameras_->Reset();
    good_poses_reset_ = true;
    stats->event = StrCat("the cameras moved only ", stats->camera_correction_deg, " deg on average by step ",
                          adam_.step(), ": taken for good poses, their corrections are zeroed and held ",
                          config_.cameras.good_poses_resume_step == 0
                              ? std::string("for the rest of the run")
                              : StrCat("until step ", config_.cameras.good_poses_resume_step),
                          " (fast.cameras.good_poses_deg)");
    stats->camera_correction_deg = 0;
  }
}

}  // namespace nerf
