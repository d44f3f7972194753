// The fast model (`--model fast`): the hash-grid field sampled by marching an occupancy grid, on the
// same rays, compositing kernels, loss and Adam as the seed model.
//
// It is assembled from parts, each with its own state and checkpoint share:
//   the field       FastField (fast_field.h): hash grid + MLPs, forward and backward, over the
//                   flat parameter buffer that the model owns with its Adam;
//   the sampler     FastSampler (fast_sampler.h): the sampling box, the occupancy grid, the
//                   marching, and the cut of the samples behind each ray's opaque point;
//   the rays        FastRaySource (fast_ray_source.h): the step's rays, jitter and targets;
//   the renderer    fast_render.cc with BakedRenderGrid (baked_render_grid.h), the finer grid it
//                   marches;
//   the cameras     FastCameraRefiner (camera_refiner.h): camera refinement, called through
//                   CorrectRays (forward on the rays) and Backward (d rays -> d cameras).
//
// Training step (Step, in stages): draw rays -> march each through occupied cells of the sampling
// box with a fixed step (jittered per ray) -> hash encoding and densities in waves along the rays,
// each ray cut behind its opaque point (occluded_samples.h) -> loss and MLP reverse pass in chunks
// of rays on both cores (nerf/models/fast/fast_loss.h, per-thread gradient buffers) -> hash-table
// scatter split by level across threads -> Adam (sparse on the tables). The number of rays per step
// adapts so that a step costs about `batch_samples` samples (its
// visible ones and half the occluded ones evaluated). Rendering (nerf/models/fast/fast_render.cc)
// marches a pool of live rays, topped up tile by tile, in waves of a few samples per ray, with early
// ray termination, on a finer occupancy grid baked at the end of training.
#ifndef NERF_MODELS_FAST_FAST_MODEL_H_
#define NERF_MODELS_FAST_FAST_MODEL_H_

#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <vector>

#include "nerf/cameras/camera_refinement.h"
#include "nerf/cameras/ray_batch.h"
#include "nerf/models/fast/baked_render_grid.h"
#include "nerf/models/fast/camera_gradient.h"
#include "nerf/models/fast/camera_refiner.h"
#include "nerf/models/fast/fast_field.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/fast/fast_model_config.h"
#include "nerf/models/fast/fast_ray_source.h"
#include "nerf/models/fast/fast_sampler.h"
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
  double cameras = 0;        // camera refinement: corrected rays and the cameras' reverse pass
  double samples = 0;        // samples marched
  double evaluated = 0;      // of those, samples encoded and given a density (CutOccludedSamples)
  double occluded = 0;       // of the marched, samples behind transmittance min_transmittance (rendering skips them)
};

// What one rendered image cost (summed over both cores' threads for the seconds).
struct FastRenderStats {
  double march_seconds = 0, field_seconds = 0, composite_seconds = 0;
  double samples = 0;        // field evaluations
  double composited = 0;     // of those, the ones composited before their ray ended
  double coloured = 0;       // of those, the ones whose weight is given a colour (max_skipped_colour_weight)
  double rays = 0;           // rays that entered the sampling box
  double outer_samples = 0;  // contracted space: samples beyond the unit cube
};

class FastModel : public TrainableModel {
 public:
  // `scene` must outlive the model; its images are needed only for Step().
  FastModel(const FastModelConfig& config, const PreparedScene* scene);

  StepStats Step() override;
  // Training steps, counted across a field restart (the field's own are adam_.step()).
  int64_t step() const override { return steps_before_restart() + adam_.step(); }
  void SetRunProgress(double fraction) override { loop_.run_progress = std::clamp(fraction, 0.0, 1.0); }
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

  const FastFieldLayout& layout() const { return field_.layout; }
  const OccupancyGrid& occupancy() const { return sampler_.occupancy(); }
  const SamplingBox& box() const { return sampler_.box(); }
  // Writing through params() drops the rendering grid baked from them.
  FloatBuffer& params() {
    DropRenderOccupancy();
    return params_;
  }
  double mean_samples_per_ray() const { return loop_.mean_samples_per_ray; }
  const FastStepTimings& timings() const { return loop_.timings; }
  // The last step's samples (after occluded ones were dropped) and the gradient it gave Adam: what
  // the tests check against FastBatchLossAndGradient.
  const FastSamples& last_samples() const { return step_.samples; }
  const FloatBuffer& last_gradient() const { return grads_; }
  // Camera refinement: the corrections (null when off), and the last step's rays with their
  // sources (what the tests check against FastBatchCameraGradient).
  const CameraCorrections* cameras() const { return cameras_ ? &cameras_->corrections() : nullptr; }
  // Training steps before the field started over (CameraRefinementOptions::restart_field_deg); 0 if
  // it has not.
  int64_t steps_before_restart() const { return cameras_ ? cameras_->steps_before_restart() : 0; }
  const std::vector<Ray<float>>& last_rays() const { return step_.batch.rays; }
  RayCameras LastRayCameras() const;

 private:
  struct ThreadState {
    FastField<float>::Context ctx;  // occupancy updates and the dropping of occluded samples
    std::vector<float> raw, grads;
    FastLossWorkspace<float> loss;
  };
  // The sampler's occupancy update from the field's densities.
  void UpdateOccupancy();
  // LoadState of a version 1 or 2 file (nerf/core/checkpoint.h).
  void LoadLegacyState(const Checkpoint& checkpoint);
  static constexpr const char* kBakedGridKey = "render.baked_grid";  // bytes: BakedRenderGrid::Pack
  // A new field, optimiser and occupancy grid, as at the start of training (the camera refiner's
  // restart policy decided it).
  void RestartField();
  // The field's densities at n points in [0, 1]^3 box coordinates (the density MLP only), in the
  // caller's workspace: what the occupancy grids are updated and baked from.
  void DensitiesAt(const float* unit, size_t n, FastField<float>::Context* ctx, std::vector<float>* raw,
                   float* density) const {
    raw->resize(4 * n);
    field_.net.Forward(params_.data(), unit, nullptr, n, ctx, raw->data(), FieldPass::kInference);
    for (size_t k = 0; k < n; ++k) density[k] = (*raw)[4 * k + 3];
  }
  // The field or the training grid changed: the baked rendering grid no longer holds.
  void DropRenderOccupancy() { render_grid_.Drop(); }
  // The stages of Step, in order. DrawRays: the step's rays, their jitter, backgrounds and targets
  // (the ray source's); returns the count. MarchSamples: their samples in occupied cells (the
  // sampler's; the rays past about twice batch_samples are left out); returns the rays kept.
  int DrawRays();
  int MarchSamples(int n_rays);
  // The sampler's occlusion cut, before the colour MLP and the reverse pass, with the field
  // encoding the samples it evaluates; the kept samples' features land in step_.features. Returns
  // the samples kept; adds the seconds spent in the hash encoding to *encode_seconds.
  size_t EncodeVisibleSamples(double* encode_seconds);
  // One wave of it: the hash features of the n samples wave[0..n) into features (dims each, in
  // that order) and their densities.
  void EvaluateWave(const uint32_t* wave, size_t n, float* features, float* densities, double* encode_seconds);
  // The distortion loss's per-sample distances for this step, or none when it is off.
  void SetDistortionTerm(bool on) {
    sampler_.SetDistortionTerm(step_.batch, step_.jitter, on ? loop_.distortion_weight : 0.0, &step_.samples);
  }
  // The loss terms (nerf/models/fast/fast_loss.h) in chunks of rays on both cores; MLP gradients
  // into grads_, d loss / d grid output (the features' gradient times their level weights) into
  // step_.d_features. with_param_gradient false: only d loss / d features and d loss / d SH
  // (fitting a camera with the field frozen).
  FastLossTerms LossAndMlpBackward(bool with_view_gradient = false, bool with_param_gradient = true);
  // The hash tables' part of grads_, from step_.d_features.
  void HashBackward();
  // The camera refiner's backward on this step's rays (at most CameraRefinementOptions::max_rays),
  // from step_.d_features and step_.d_sh; false when the cameras' gradient is not finite.
  bool CameraBackward(FastCameraRefiner* refiner);
  // The stage whose gradient is not finite (empty: none), for StepStats::non_finite.
  std::string NonFiniteGradient(double loss, bool cameras_finite) const;
  // After the step's Adam update: the next step's ray count, and the occupancy update when due.
  void ResizeBatchAndUpdateOccupancy(int n_rays, size_t marched, size_t visible);
  // After a step that refined the cameras: the refiner's restart and good-poses policies (a field
  // restart, or corrections zeroed and held), said in stats->event.
  void SettleCameras(StepStats* stats);

  // The field: its layout, the hash grid and MLPs on it, and a workspace per thread to run them in.
  struct FieldPart {
    explicit FieldPart(const FastFieldConfig& config) : layout(config), net(layout) {}
    FieldPart(const FieldPart&) = delete;
    FieldPart& operator=(const FieldPart&) = delete;
    FastFieldLayout layout;
    FastField<float> net;
    std::vector<ThreadState> threads;
  };
  // A step's buffers, from its rays to the gradients of their samples.
  struct StepBuffers {
    RayBatch batch;
    std::vector<float> jitter;  // per ray
    FastSamples samples;
    // Per kept sample the hash features and d loss / d them; per ray d L / d SH(view direction)
    // (camera refinement); the positions of the wave being encoded.
    std::vector<float> features, d_features, d_sh, wave_positions;
  };
  // What sizes the steps and what they report.
  struct StepLoop {
    int batch_rays = 0;            // the next step's; follows the cost of a ray
    int batch_samples = 0;         // config_.batch_samples
    double distortion_weight = 0;  // config_.distortion_weight_for this scene's space
    double run_progress = 0;
    FastStepTimings timings;
    double mean_samples_per_ray = 0;  // last step
    double mean_distortion = 0;       // per ray, last step
    double occluded_fraction = 0;     // last step: samples behind transmittance min_transmittance
  };

  FastModelConfig config_;
  const PreparedScene* scene_;
  FieldPart field_;
  // The field's parameters and gradients in flat buffers, and the optimiser over them.
  FloatBuffer params_, grads_;
  Adam adam_;
  FastSampler sampler_;
  mutable BakedRenderGrid render_grid_;         // PrepareForRendering's
  std::unique_ptr<FastCameraRefiner> cameras_;  // null when off
  FastRaySource rays_;
  StepBuffers step_;
  StepLoop loop_;
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_MODEL_H_
