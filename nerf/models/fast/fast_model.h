// The fast model (`--model fast`): the hash-grid field sampled by marching an occupancy grid, on the
// same rays, compositing kernels, loss and Adam as the seed model.
//
// Training step (Step, in stages): draw rays -> march each through occupied cells of the sampling
// box with a fixed step (jittered per ray) -> hash encoding and densities in waves along the rays,
// each ray cut behind its opaque point (occluded_samples.h) -> loss and MLP reverse pass in chunks
// of rays on both cores (nerf/models/fast/fast_loss.h, per-thread gradient buffers) -> hash-table
// scatter split by level across threads -> Adam (sparse on the tables). The number of rays per step
// adapts so that a step costs about `batch_samples` (NDC scenes: `batch_samples_ndc`) samples (its
// visible ones and half the occluded ones evaluated). Rendering (nerf/models/fast/fast_render.cc)
// marches a pool of live rays, topped up tile by tile, in waves of a few samples per ray, with early
// ray termination, on a finer occupancy grid baked at the end of training.
#ifndef NERF_MODELS_FAST_FAST_MODEL_H_
#define NERF_MODELS_FAST_FAST_MODEL_H_

#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <mutex>
#include <vector>

#include "nerf/cameras/camera_refinement.h"
#include "nerf/cameras/error_map.h"
#include "nerf/cameras/ray_batch.h"
#include "nerf/models/fast/camera_gradient.h"
#include "nerf/models/fast/fast_field.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/fast/fast_model_config.h"
#include "nerf/models/fast/occluded_samples.h"
#include "nerf/models/model.h"
#include "nerf/optim/adam.h"
#include "nerf/rendering/occupancy_grid.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {

// Wall-clock seconds per stage of the training steps so far (both cores), for profiling.
struct FastStepTimings {
  double sample = 0, march = 0, adam = 0, occupancy = 0;
  double encode = 0;         // the hash encoding of the evaluated samples
  double visibility = 0;     // the density MLP on the evaluated samples, and the cut behind opaque ones
  double field = 0;          // loss and the MLPs' forward and reverse passes on the kept samples, summed
  double hash_backward = 0;  // the tables' scatter
  double cameras = 0;  // camera refinement: corrected rays and the cameras' reverse pass
  double samples = 0;  // samples marched
  double evaluated = 0;  // of those, samples encoded and given a density (CutOccludedSamples)
  double occluded = 0;  // of the marched, samples behind transmittance min_transmittance (rendering skips them)
};

// What one rendered image cost (summed over both cores' threads for the seconds).
struct FastRenderStats {
  double march_seconds = 0, field_seconds = 0, composite_seconds = 0;
  double samples = 0;  // field evaluations
  double composited = 0;  // of those, the ones composited before their ray ended
  double coloured = 0;    // of those, the ones whose weight is given a colour (max_skipped_colour_weight)
  double rays = 0;     // rays that entered the sampling box
  double outer_samples = 0;  // contracted space: samples beyond the unit cube
};

class FastModel : public TrainableModel {
 public:
  // `scene` must outlive the model; its images are needed only for Step().
  FastModel(const FastModelConfig& config, const PreparedScene* scene);

  StepStats Step() override;
  // Training steps, counted across a field restart (the field's own are adam_.step()).
  int64_t step() const override { return steps_before_restart_ + adam_.step(); }
  void SetRunProgress(double fraction) override { run_progress_ = std::clamp(fraction, 0.0, 1.0); }
  RenderedImage Render(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam) const override {
    return Render(camera, world_from_cam, nullptr);
  }
  bool RefinedCameras(std::vector<Eigen::Matrix4d>* world_from_cams, double* focal_scale) const override;
  Eigen::Matrix4d FitViewPose(int view, int steps) override;
  // As Render, adding what it cost to *stats (if not null).
  RenderedImage Render(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                       FastRenderStats* stats) const;
  // Bakes the rendering grid (render_occupancy_factor) unless it is baked, off, or over its budget;
  // true when it baked one now. SaveState keeps a baked grid in the checkpoint (its render cache)
  // and LoadState restores it, so a trained model is baked once.
  bool PrepareForRendering() const override;
  bool VolumeDensityAt(const float* points, size_t n, float* density) const override;
  // The grid rendering marches: the one PrepareForRendering baked, until the field next changes;
  // otherwise the training grid.
  const OccupancyGrid& RenderOccupancy() const;
  // Points the refinement's bake evaluates now; 0 when it is off or over render_occupancy_max_points.
  double RenderOccupancyPoints() const;
  void SaveState(Checkpoint* checkpoint) const override;
  void LoadState(const Checkpoint& checkpoint) override;
  std::string Describe() const override;

  const FastFieldLayout& layout() const { return layout_; }
  const OccupancyGrid& occupancy() const { return occupancy_; }
  const SamplingBox& box() const { return box_; }
  // Writing through params() drops the rendering grid baked from them.
  FloatBuffer& params() {
    DropRenderOccupancy();
    return params_;
  }
  double mean_samples_per_ray() const { return mean_samples_per_ray_; }
  const FastStepTimings& timings() const { return timings_; }
  // The last step's samples (after occluded ones were dropped) and the gradient it gave Adam: what
  // the tests check against FastBatchLossAndGradient.
  const FastSamples& last_samples() const { return samples_; }
  const FloatBuffer& last_gradient() const { return grads_; }
  // Camera refinement: the corrections (null when off), and the last step's rays with their
  // sources (what the tests check against FastBatchCameraGradient).
  const CameraCorrections* cameras() const { return cameras_.get(); }
  // Training steps before the field started over (CameraRefinementOptions::restart_field_deg); 0 if
  // it has not.
  int64_t steps_before_restart() const { return steps_before_restart_; }
  const std::vector<Ray<float>>& last_rays() const { return batch_.rays; }
  RayCameras LastRayCameras() const;

 private:
  struct ThreadState {
    FastField<float>::Context ctx;  // occupancy updates and the dropping of occluded samples
    std::vector<float> raw, grads;
    FastLossWorkspace<float> loss;
  };
  void UpdateOccupancy();
  // CameraRefinementOptions::restart_field_deg: after a camera step, with the cameras' mean
  // correction, whether the field starts over now, and starting it over.
  bool FieldRestartDue(double correction_deg);
  void RestartField(double correction_deg);
  // CameraRefinementOptions::good_poses_check_step: after a camera step, whether the corrections
  // are zeroed and held for good poses now; and whether they are held at this step.
  bool GoodPosesResetDue(double correction_deg) const;
  // After a step that refined the cameras: starts the field over, or zeroes and holds the
  // corrections for good poses, when due; says which in stats->event.
  void SettleCameras(StepStats* stats);
  bool CamerasHeldForGoodPoses() const;
  // The field's learning-rate progress: the run's, or after a restart the fraction of what was
  // left at the restart, so that the restarted field gets the whole schedule in that time.
  double FieldProgress() const;
  // The field's densities at n points in [0, 1]^3 box coordinates (the density MLP only), in the
  // caller's workspace: what the occupancy grids are updated and baked from.
  void DensitiesAt(const float* unit, size_t n, FastField<float>::Context* ctx, std::vector<float>* raw,
                   float* density) const {
    raw->resize(4 * n);
    field_.Forward(params_.data(), unit, nullptr, n, ctx, raw->data(), FieldPass::kInference);
    for (size_t k = 0; k < n; ++k) density[k] = (*raw)[4 * k + 3];
  }
  // LoadState: the rendering grid of the checkpoint's render cache, where it was baked with this
  // configuration's render_occupancy_factor and _points (else none, baked again when asked).
  void LoadRenderCache(const std::string& cache);
  // The field or the training grid changed: the baked rendering grid no longer holds.
  void DropRenderOccupancy() {
    std::lock_guard<std::mutex> lock(render_occupancy_mutex_);
    render_occupancy_.reset();
  }
  // The stages of Step, in order. DrawRays: the step's rays, their jitter, backgrounds and targets;
  // returns the count. MarchSamples: their samples in occupied cells (the rays past about twice
  // batch_samples are left out); returns the rays kept.
  int DrawRays();
  int MarchSamples(int n_rays);
  // Drops, per ray, the samples behind the point where less than min_transmittance of its light is
  // left (as rendering stops there), before the colour MLP and the reverse pass, and gives the rest
  // their hash features. The densities that decide it are evaluated in waves along the rays
  // (CutOccludedSamples), so most samples behind a surface are never encoded. Returns the samples
  // kept; adds the seconds spent in the hash encoding to *encode_seconds.
  size_t EncodeVisibleSamples(double* encode_seconds);
  // One wave of it: the hash features of the n samples wave[0..n) into features (dims each, in
  // that order) and their densities.
  void EvaluateWave(const uint32_t* wave, size_t n, float* features, float* densities, double* encode_seconds);
  // The distortion loss's per-sample distances for this step, or none when it is off.
  void SetDistortionTerm(bool on);
  // The loss terms (nerf/models/fast/fast_loss.h) in chunks of rays on both cores; MLP gradients into grads_,
  // d loss / d grid output (the features' gradient times their level weights) into d_features_.
  // with_param_gradient false: only d loss / d features and d loss / d SH (fitting a camera with the
  // field frozen).
  FastLossTerms LossAndMlpBackward(bool with_view_gradient = false, bool with_param_gradient = true);
  // The hash tables' part of grads_, from d_features_.
  void HashBackward();
  // Camera refinement (nerf/models/fast/fast_model_cameras.cc). CorrectRays: the drawn rays from the corrected
  // cameras. CameraBackward: d L / d camera parameters into *cameras, from d_features_ and d_sh_;
  // false when they are not finite.
  void CorrectRays(const CameraCorrections& cameras);
  bool CameraBackward(CameraCorrections* cameras);
  // RGBA scenes shown on white (config_.random_background) and opaque photos
  // (config_.random_background_opaque) train against random background colours.
  bool TrainsOnRandomBackgrounds() const;

  FastModelConfig config_;
  const PreparedScene* scene_;
  FastFieldLayout layout_;
  FastField<float> field_;
  SamplingBox box_;
  OccupancyGrid occupancy_;
  // PrepareForRendering's grid (null: none since the last change).
  mutable std::mutex render_occupancy_mutex_;
  mutable std::unique_ptr<OccupancyGrid> render_occupancy_;
  FloatBuffer params_, grads_;
  Adam adam_;
  std::unique_ptr<RayBatchSampler> sampler_;
  std::unique_ptr<ErrorMapSampler> error_sampler_;  // instead of sampler_ where error_sampling > 0
  std::vector<float> ray_squared_errors_;           // per ray of the step, for error_sampler_
  RayBatch batch_;
  std::vector<ThreadState> threads_;
  int batch_rays_;
  int occupancy_updates_ = 0;
  FastStepTimings timings_;
  double mean_samples_per_ray_ = 0;
  double mean_distortion_ = 0;  // per ray, last step
  double last_occluded_fraction_ = 0;  // last step: samples behind transmittance min_transmittance
  float distortion_scale_;  // ray-space distance -> units of the scene's depth range
  double distortion_weight_;  // config_.distortion_weight_for this scene's space
  int batch_samples_;         // config_.batch_samples_for this scene's space
  double run_progress_ = 0;
  // Field restart: the steps and the run's progress before it (0 if none), the cameras' mean
  // correction then, and the settling test's correction at its last window.
  static constexpr size_t kRestartState = 3;  // checkpoint values (fast_model_state.cc)
  int64_t steps_before_restart_ = 0;
  double restart_progress_ = 0, restart_correction_deg_ = 0, window_correction_deg_ = 0;
  // Whether the good-poses check zeroed the corrections (known, after a resume, only while they are
  // held: a checkpoint keeps no flag, the held corrections are exactly zero).
  bool good_poses_reset_ = false;
  // Per-step buffers: the samples, their features and densities, and spares to gather into.
  FastSamples samples_;
  std::vector<float> jitter_;  // per ray
  // Per ray, for counting its samples with MarchSegments: its lattice (empty where the ray misses
  // the box), the lattice index reached, its slot (the ray's own index).
  std::vector<RayLattice> lattices_;
  std::vector<int> march_indices_, march_slots_;
  // The first wave of CutOccludedSamples: lego's lit rays keep a few samples each.
  static constexpr int kFirstWaveSamples = 8;
  std::vector<float> features_, d_features_, wave_positions_;
  size_t last_evaluated_ = 0;  // last step: samples whose density was evaluated
  std::vector<float> spare_t_, spare_deltas_, spare_positions_, spare_directions_, spare_features_;
  // Camera refinement: the corrections of the training views (null when off), each view's slot in
  // them (-1: not refined), and per step d L / d SH(view direction) per ray and d L / d positions.
  std::unique_ptr<CameraCorrections> cameras_;
  std::vector<int> camera_of_view_;
  std::vector<float> d_sh_, d_positions_;
  std::vector<std::vector<double>> thread_camera_grads_;
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_MODEL_H_
