#include "nerf/models/fast/camera_refiner.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "nerf/models/fast/camera_gradient.h"
#include "util/error.h"

namespace nerf {

FastCameraRefiner::FastCameraRefiner(const CameraRefinementOptions& options, const PreparedScene* scene,
                                     std::vector<int> slot_of_view)
    : options_(options),
      scene_(scene),
      slot_of_view_(std::move(slot_of_view)),
      corrections_(1 + *std::max_element(slot_of_view_.begin(), slot_of_view_.end()), options) {
  CheckInput(slot_of_view_.size() == scene->views.size(), "camera refinement", "slots for ", slot_of_view_.size(),
             " views of a scene with ", scene->views.size());
}

std::vector<int> FastCameraRefiner::TrainingViewSlots(const PreparedScene& scene) {
  std::vector<int> slots(scene.views.size(), -1);
  const std::vector<int> train = scene.ViewsInSplit(Split::kTrain);
  for (size_t k = 0; k < train.size(); ++k) slots[train[k]] = static_cast<int>(k);
  return slots;
}

void FastCameraRefiner::CorrectRays(RayBatch* batch) const {
  const int n = static_cast<int>(batch->rays.size());
#pragma omp parallel for schedule(static)
  for (int r = 0; r < n; ++r) {
    const int slot = slot_of_view_[batch->views[r]];
    if (slot < 0) continue;
    const PreparedView& view = scene_->views[batch->views[r]];
    double p[kCameraParams];
    corrections_.CameraParams(slot, p);
    batch->rays[r] = CorrectedCameraRay(view.camera, view.world_from_cam, batch->pixels[2 * r],
                                        batch->pixels[2 * r + 1], scene_->space, p);
  }
}

bool FastCameraRefiner::Backward(const RayBatch& batch, const FastSamples& s, int n_rays, const SamplingBox& box,
                                 const HashGrid& grid, const float* grid_params, const float* d_features,
                                 const float* d_sh) {
  const size_t total = s.offsets[n_rays];
  const int dims = grid.config().output_dims();
  d_positions_.assign(3 * total, 0.0f);
  thread_grads_.resize(omp_get_max_threads());
#pragma omp parallel
  {
    // d L / d positions: each thread its own samples, all levels.
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
    const size_t first = total * thread / n_threads, last = total * (thread + 1) / n_threads;
    grid.PositionBackward(grid_params, s.positions.data() + 3 * first, last - first, d_features + dims * first,
                          d_positions_.data() + 3 * first);
#pragma omp barrier
    std::vector<double>& grads = thread_grads_[thread];
    grads.assign(corrections_.n_params(), 0.0);
#pragma omp for schedule(dynamic, 64)
    for (int r = 0; r < n_rays; ++r) {
      const int slot = slot_of_view_[batch.views[r]];
      if (slot < 0 || s.counts[r] == 0) continue;
      float d_ray[6];
      RayGradientFromSamples(batch.rays[r], &s.t[s.offsets[r]], s.counts[r], box, &d_positions_[3 * s.offsets[r]],
                             d_ray);
      double g[kCorrectedRayOutputs], p[kCameraParams], d_p[kCameraParams];
      for (int k = 0; k < 6; ++k) g[k] = d_ray[k];
      for (int k = 0; k < SphericalHarmonics4::kOutputs; ++k) g[6 + k] = d_sh[SphericalHarmonics4::kOutputs * r + k];
      corrections_.CameraParams(slot, p);
      const PreparedView& view = scene_->views[batch.views[r]];
      CameraGradientOfRay(view.camera, view.world_from_cam, batch.pixels[2 * r], batch.pixels[2 * r + 1], scene_->space,
                          p, g, d_p);
      for (int k = 0; k < 6; ++k) grads[6 * slot + k] += d_p[k];
      grads.back() += d_p[6];
    }
  }
  corrections_.ZeroGradient();
  for (const std::vector<double>& grads : thread_grads_) corrections_.AddFlatGradient(grads.data());
  return corrections_.GradientIsFinite();
}

bool FastCameraRefiner::RefinesAt(int64_t field_step) const {
  return field_step >= options_.start_step && !HeldForGoodPoses(field_step);
}

bool FastCameraRefiner::FieldRestartDue(int64_t field_step, double run_progress, double correction_deg) {
  constexpr int kWindowSteps = 100;
  constexpr double kSettledGrowth = 0.05;  // of the correction, over one window
  if (steps_before_restart_ > 0 || options_.restart_field_deg <= 0 || run_progress >= options_.restart_before) {
    return false;
  }
  if (field_step % kWindowSteps != 0) return false;
  const double previous = window_correction_deg_;
  window_correction_deg_ = correction_deg;
  return correction_deg >= options_.restart_field_deg && correction_deg - previous < kSettledGrowth * correction_deg;
}

bool FastCameraRefiner::GoodPosesResetDue(int64_t field_step, double correction_deg) const {
  return steps_before_restart_ == 0 && options_.good_poses_check_step > options_.start_step &&
         field_step == options_.good_poses_check_step && correction_deg < options_.good_poses_deg;
}

bool FastCameraRefiner::HeldForGoodPoses(int64_t field_step) const {
  const int resume = options_.good_poses_resume_step;
  return good_poses_reset_ && steps_before_restart_ == 0 && (resume == 0 || field_step < resume);
}

FastCameraRefiner::Settling FastCameraRefiner::Settle(int64_t field_step, double run_progress, double correction_deg,
                                                      std::string* event) {
  if (FieldRestartDue(field_step, run_progress, correction_deg)) {
    // Before a restart the field's steps are all the run's. The corrections keep their values and
    // optimiser.
    steps_before_restart_ = field_step;
    restart_progress_ = run_progress;
    restart_correction_deg_ = correction_deg;
    *event = StrCat("the cameras moved ", correction_deg,
                    " deg on average and settled: the field starts over on the corrected poses "
                    "(fast.cameras.restart_field_deg)");
    return Settling::kRestartField;
  }
  if (GoodPosesResetDue(field_step, correction_deg)) {
    corrections_.Reset();
    good_poses_reset_ = true;
    *event = StrCat("the cameras moved only ", correction_deg, " deg on average by step ", field_step,
                    ": taken for good poses, their corrections are zeroed and held ",
                    options_.good_poses_resume_step == 0 ? std::string("for the rest of the run")
                                                         : StrCat("until step ", options_.good_poses_resume_step),
                    " (fast.cameras.good_poses_deg)");
    return Settling::kHeldForGoodPoses;
  }
  return Settling::kNone;
}

double FastCameraRefiner::FieldProgress(double run_progress) const {
  if (steps_before_restart_ == 0) return run_progress;
  return std::clamp((run_progress - restart_progress_) / std::max(1e-9, 1.0 - restart_progress_), 0.0, 1.0);
}

std::string FastCameraRefiner::Describe() const {
  std::string text = DescribeCorrections(corrections_);
  if (steps_before_restart_ > 0) {
    text += StrCat(", field started over at step ", steps_before_restart_, " (", std::round(100 * restart_progress_),
                   "% of the run) once the cameras had moved ", restart_correction_deg_, " deg");
  }
  return text;
}

void FastCameraRefiner::SaveState(Checkpoint* checkpoint) const {
  checkpoint->RemovePrefix("cameras.");
  corrections_.SaveState("cameras", checkpoint);
  checkpoint->SetInteger("cameras.steps_before_restart", steps_before_restart_);
  checkpoint->SetReal("cameras.restart_progress", restart_progress_);
  checkpoint->SetReal("cameras.restart_correction_deg", restart_correction_deg_);
}

void FastCameraRefiner::LoadState(const Checkpoint& checkpoint) {
  corrections_.LoadState(checkpoint, "cameras");
  steps_before_restart_ = checkpoint.Integer("cameras.steps_before_restart");
  restart_progress_ = checkpoint.Real("cameras.restart_progress");
  restart_correction_deg_ = checkpoint.Real("cameras.restart_correction_deg");
  window_correction_deg_ = 0;
  AfterLoad(checkpoint.step());
}

void FastCameraRefiner::AfterLoad(int64_t step) {
  CheckInput(steps_before_restart_ >= 0 && steps_before_restart_ <= step, "checkpoint", "field restart after its step");
  good_poses_reset_ = false;
  if (steps_before_restart_ == 0 && options_.good_poses_check_step > options_.start_step &&
      step >= options_.good_poses_check_step) {
    const std::vector<float>& p = corrections_.params();
    good_poses_reset_ = std::all_of(p.begin(), p.end(), [](float x) { return x == 0.0f; });
  }
}

bool FastCameraRefiner::IsLegacyStateSize(size_t size) const {
  return size == 0 || size == LegacyStateSize() || size == LegacyStateSize() - kRestartState;
}

void FastCameraRefiner::LoadLegacyState(const Checkpoint& checkpoint, size_t param_offset, const float* state,
                                        size_t state_size) {
  CheckInput(IsLegacyStateSize(state_size), "checkpoint", "camera refinement state of ", state_size, " values");
  steps_before_restart_ = 0;
  restart_progress_ = restart_correction_deg_ = window_correction_deg_ = 0;
  if (state_size == LegacyStateSize()) {
    const float* restart = state + LegacyStateSize() - kRestartState;
    steps_before_restart_ = static_cast<int64_t>(restart[0]);
    restart_progress_ = restart[1];
    restart_correction_deg_ = restart[2];
  }
  ReadLegacyOptimisedBlock(checkpoint, param_offset, corrections_.n_params(), corrections_.params().data(),
                           &corrections_.adam());
  if (state_size > 0) {
    corrections_.LoadLegacyUpdateState(state);
  } else {  // an estimate: one camera step per training step since start_step
    corrections_.adam().set_step(std::max<int64_t>(0, checkpoint.step() - options_.start_step));
  }
  AfterLoad(checkpoint.step());
}

}  // namespace nerf
