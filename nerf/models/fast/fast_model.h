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
#include "nerf/models/fast/occluded_samples.h"
#include "nerf/models/model.h"
#include "nerf/optim/adam.h"
#include "nerf/rendering/occupancy_grid.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {

struct FastModelConfig {
  FastFieldConfig field;
  OccupancyGridConfig occupancy;
  int marching_steps = 1024;       // samples along the sampling box's diagonal (box scenes)
  // NDC scenes: samples across the depth range z in [-1, 1]. Steps run about as fast at any count
  // (with fewer rays each: the extra samples are mostly occluded, which a step's budget counts at
  // half), so this trades PSNR against rendering time: fern after 15 minutes gained 0.32 dB from 96
  // to 192 and nothing more at 256, for 1.6x the rendering time of 96 (docs/EVIDENCE.md).
  int ndc_depth_steps = 192;
  // Contracted (360) scenes: the lattice beyond the unit cube, in contracted space, is this many
  // times coarser than inside it (the background is seen at a fraction of the subject's detail).
  double outer_lattice_scale = 4;
  int max_samples_per_ray = 1024;
  // Target cost of a training step, in samples (the rays per step adapt: a ray costs its visible
  // samples and half of its occluded ones that were evaluated). Lego, 10 minutes: 2^17 scored above
  // both 2^18 (fewer, larger steps) and 2^16 (docs/EVIDENCE.md).
  int batch_samples = 1 << 17;
  // NDC (forward-facing) scenes: fern's 15 minutes scored higher on 2^16 (more, smaller steps) than
  // on 2^17, and far lower on 2^18.
  int batch_samples_ndc = 1 << 16;
  int batch_samples_for(const RaySpace& space) const { return space.ndc ? batch_samples_ndc : batch_samples; }
  int initial_batch_rays = 4096;
  int max_batch_rays = 1 << 16;
  // Training rays from an error map (nerf/cameras/error_map.h): this fraction of each draw in
  // proportion to the recent error of 8 x 8 pixel cells, the rest uniformly, each ray's loss weighed
  // by (p_uniform / p)^error_sampling_correction. 0: rays in shuffled epochs (RayBatchSampler).
  double error_sampling = 0;
  double error_sampling_correction = 0.6;
  double learning_rate = 1e-2;
  // Box scenes: thousands of steps over which the learning rate falls 10x.
  double lrate_decay = 20;
  // NDC (forward-facing) scenes: faster, so the field settles before it overfits a capture's few
  // views. Fern, 15 minutes (~35k steps): at 20 its held-out PSNR peaked at 9 minutes and fell
  // after, at 15 it held to 12 minutes and ended higher; 30 scored lower (docs/EVIDENCE.md).
  double lrate_decay_ndc = 15;
  // Contracted (360) scenes: 0, no step decay, only the budget's anneal. Their held-out PSNR still
  // climbs at the end of a budget, where the step decay has slowed the field (docs/EVIDENCE.md).
  double lrate_decay_360 = 0;
  // The learning rate also falls exponentially over the run's budget, to this fraction of its start
  // at the end (1: off). Box and NDC scenes: off, their step decay alone scored higher on lego and
  // fern (docs/EVIDENCE.md). Contracted (360) scenes: their only decay; 0.3 led 0.1 on bonsai.
  double budget_decay = 1;
  double budget_decay_360 = 0.3;
  double adam_beta1 = 0.9, adam_beta2 = 0.99, adam_epsilon = 1e-15;
  // Early ray termination when rendering (and the samples training keeps): what is left of the light
  // past this transmittance changes PSNR by hundredths of a dB (instant-ngp stops at 1e-4;
  // docs/EVIDENCE.md).
  double min_transmittance = 1e-2;
  // Rendering gives a sample a colour (runs the colour MLP, two fifths of the MLP work, on it)
  // unless the compositing weights T_i alpha_i of the ray's samples left without one, its own
  // included, add up to at most this: the colours left out change each channel of a pixel by at most
  // this much. Most of them are the faint samples in front of surfaces and on rays that miss.
  double max_skipped_colour_weight = 1e-3;
  // Rendering (not training) marches an occupancy grid render_occupancy_factor times finer than
  // training's, baked from the field by PrepareForRendering (OccupancyGrid::Refined) at the end of
  // training and saved with it: the empty parts of occupied cells then cost no samples. 1: off. The
  // bake takes the largest density at render_occupancy_points^3 stratified points per fine cell
  // (one point misses thin parts); it is left out, and Describe says so, where it would evaluate
  // more than render_occupancy_max_points points: grids with much fog, where it would cost many
  // seconds (~13 M points per second on 2 cores) and save few samples (docs/EVIDENCE.md).
  int render_occupancy_factor = 2;
  int render_occupancy_points = 2;
  double render_occupancy_max_points = 1e8;
  // RGBA scenes shown on white: train each ray against its pixel composited on a random colour
  // (instant-ngp does the same), so the field must learn transparency instead of painting white
  // where the object is not. Rendering still composites on white.
  bool random_background = true;
  // Opaque photos (no alpha channel) see a surface at every pixel: train them on random backgrounds
  // too, so that transparency left along a ray costs loss and rays become opaque (then end early).
  // Rendering composites on black. Alone it makes the field opaque but foggy; with the distortion
  // loss, opaque surfaces that rays stop at in few samples.
  bool random_background_opaque = true;
  // Weight of mip-NeRF 360's distortion loss (nerf/rendering/distortion_loss.h) in the training loss, per ray,
  // with ray distance measured in units of the scene's depth range (the box diagonal; NDC: z in
  // [-1, 1]). It turns fog into surfaces, which rays then cross in a few samples. 0: off.
  // Box scenes (synthetic): off; the weights per kind of space are in docs/EVIDENCE.md.
  double distortion_weight = 0;
  // NDC (forward-facing) scenes.
  double distortion_weight_ndc = 0.01;
  // Contracted (unbounded 360) scenes, with distances measured in the lattice parameter s. Fog in
  // the room around the subject costs samples on every ray; a stronger weight clears it.
  double distortion_weight_360 = 0.2;
  // The distortion loss acts from this step on. From the first step, while the field is still
  // uniform fog, it is cheapest to satisfy by making every ray opaque right in front of its camera,
  // and the field never recovers; 256 is the end of the occupancy grid's warm-up.
  int distortion_start_step = 256;
  // Weight decay on the hash tables: hash_l2 * sum(p^2) / (T F) added to the loss (T F: the floats
  // of a full level), applied as tiny-cuda-nn's L2 only to the entries a step's samples reach. The
  // same weight per entry at every level: on the fine levels, whose entries few rays constrain, it
  // pulls towards 0 what the views leave free. 0: off. Box scenes: off, it cost lego 1 dB at 10
  // minutes; 360 scenes: off, not measured (docs/EVIDENCE.md).
  double hash_l2 = 0;
  // NDC (forward-facing) scenes: fern's 17 views leave much of the field free (held-out PSNR flat
  // from a third of the budget while the training PSNR climbs): at 2^17 samples per step 0.03 led
  // 0.01, 0 and 0.1; at 2^16 (more steps) 0.05 led 0.03 from 4 minutes, tied it at the end, and with
  // lrate_decay_ndc 15 ended 0.03-0.07 dB higher (docs/EVIDENCE.md).
  double hash_l2_ndc = 0.05;
  double hash_l2_360 = 0;
  // NDC scenes: the hash grid's finest resolution, in place of field.grid.finest_resolution (0: that
  // one). NDC's x and y span the image (the box is 1.5 times wider), so 1024 gives a 504-pixel-wide
  // capture about 1.4 cells per pixel; 2048's finer levels fit what its 17 views leave free (fern,
  // docs/EVIDENCE.md).
  double finest_resolution_ndc = 1024;
  // The field this scene's space trains: field, with the NDC finest resolution for NDC scenes.
  FastFieldConfig field_for(const RaySpace& space) const {
    FastFieldConfig config = field;
    if (space.ndc && finest_resolution_ndc > 0) config.grid.finest_resolution = finest_resolution_ndc;
    return config;
  }
  // This config with the field `trained` gets in every space: for a checkpoint trained in that space
  // and used on a scene of another.
  FastModelConfig WithFieldOf(const RaySpace& trained) const {
    FastModelConfig config = *this;
    config.field = field_for(trained);
    config.finest_resolution_ndc = 0;
    return config;
  }
  double lrate_decay_for(const RaySpace& space) const {
    return space.ndc ? lrate_decay_ndc : space.contracted ? lrate_decay_360 : lrate_decay;
  }
  double budget_decay_for(const RaySpace& space) const { return space.contracted ? budget_decay_360 : budget_decay; }
  double distortion_weight_for(const RaySpace& space) const {
    return space.ndc ? distortion_weight_ndc : space.contracted ? distortion_weight_360 : distortion_weight;
  }
  double hash_l2_for(const RaySpace& space) const {
    return space.ndc ? hash_l2_ndc : space.contracted ? hash_l2_360 : hash_l2;
  }
  // Camera refinement (nerf/cameras/camera_refinement.h): a pose correction per training camera and a
  // shared focal scale, learned with the field. auto | on | off; auto is off (RefinesCameras says
  // why).
  std::string refine_cameras = "auto";
  CameraRefinementOptions cameras;
  // nerf eval --refine-test-poses: steps per held-out camera, and rays per step (six parameters
  // need far fewer rays than the field).
  int pose_fit_steps = 200;
  int pose_fit_rays = 1024;
  uint64_t seed = 0;
  void Check() const;  // throws InputError naming the option
};

// Keys, ranges and help (nerf/core/options.h). The field's options sit at the top level.
template <typename V>
void VisitOptions(V& v, FastModelConfig* c) {
  VisitOptions(v, &c->field);
  v.Object("occupancy", [&](auto& occupancy) { VisitOptions(occupancy, &c->occupancy); });
  v.Number("marching_steps", &c->marching_steps, 16, 1 << 16, "box and 360 scenes: samples along the box's diagonal");
  v.Number("ndc_depth_steps", &c->ndc_depth_steps, 16, 1 << 16, "NDC scenes: samples across the depth range");
  v.Number("outer_lattice_scale", &c->outer_lattice_scale, 1, 64,
           "360 scenes: how much coarser the lattice is beyond the unit cube");
  v.Number("max_samples_per_ray", &c->max_samples_per_ray, 1, 1 << 16, "samples per ray at most");
  v.Number("batch_samples", &c->batch_samples, 1024, 1 << 24,
           "box and 360 scenes: a training step's cost in samples: visible ones, half the occluded ones evaluated "
           "(rays adapt)");
  v.Number("batch_samples_ndc", &c->batch_samples_ndc, 1024, 1 << 24, "NDC scenes: a training step's cost in samples");
  v.Number("initial_batch_rays", &c->initial_batch_rays, 1, 1 << 20, "rays of the first step");
  v.Number("max_batch_rays", &c->max_batch_rays, 1, 1 << 22, "rays per step at most (>= initial_batch_rays)");
  v.Number("error_sampling", &c->error_sampling, 0, 0.99,
           "share of the training rays drawn in proportion to recent error (0: shuffled epochs)");
  v.Number("error_sampling_correction", &c->error_sampling_correction, 0, 1,
           "exponent of the error-drawn rays' loss weights (1: importance sampling, 0: none)");
  v.Number("learning_rate", &c->learning_rate, 1e-9, 10, "Adam's learning rate at the start");
  v.Number("lrate_decay", &c->lrate_decay, 1e-6, 1e9,
           "box scenes: thousands of steps over which the learning rate falls 10x");
  v.Number("lrate_decay_ndc", &c->lrate_decay_ndc, 1e-6, 1e9,
           "NDC scenes: thousands of steps over which the learning rate falls 10x");
  v.Number("lrate_decay_360", &c->lrate_decay_360, 0, 1e9,
           "360 scenes: thousands of steps over which the learning rate falls 10x (0: no step decay)");
  v.Number("budget_decay", &c->budget_decay, 1e-6, 1,
           "box and NDC scenes: the learning rate also falls over the budget to this fraction at its end (1: off)");
  v.Number("budget_decay_360", &c->budget_decay_360, 1e-6, 1,
           "360 scenes: the learning rate falls over the budget to this fraction at its end (1: off)");
  v.Number("adam_beta1", &c->adam_beta1, 0, 0.99999, "Adam's first-moment decay");
  v.Number("adam_beta2", &c->adam_beta2, 0, 0.99999, "Adam's second-moment decay");
  v.Number("adam_epsilon", &c->adam_epsilon, 1e-30, 1, "Adam's epsilon");
  v.Number("min_transmittance", &c->min_transmittance, 0, 0.99, "rays end once their transmittance falls below this");
  v.Number("max_skipped_colour_weight", &c->max_skipped_colour_weight, 0, 1,
           "rendering: per ray, samples get no colour while their summed weight stays within this");
  v.Number("render_occupancy_factor", &c->render_occupancy_factor, 1, 4,
           "rendering: how many times finer the occupancy grid baked from the field is (1: off)");
  v.Number("render_occupancy_points", &c->render_occupancy_points, 1, 8,
           "rendering: points per axis of each fine cell at which the bake evaluates the density");
  v.Number("render_occupancy_max_points", &c->render_occupancy_max_points, 0, 1e12,
           "rendering: no bake where it would evaluate more points than this");
  v.Flag("random_background", &c->random_background, "RGBA scenes: train on a random background colour per ray");
  v.Flag("random_background_opaque", &c->random_background_opaque,
         "opaque photos (not 360): train on a random background colour per ray");
  v.Number("distortion_weight", &c->distortion_weight, 0, 1e3, "box scenes: weight of the distortion loss");
  v.Number("distortion_weight_ndc", &c->distortion_weight_ndc, 0, 1e3, "NDC scenes: weight of the distortion loss");
  v.Number("distortion_weight_360", &c->distortion_weight_360, 0, 1e3, "360 scenes: weight of the distortion loss");
  v.Number("distortion_start_step", &c->distortion_start_step, 0, 1e9, "the distortion loss acts from this step on");
  v.Number("hash_l2", &c->hash_l2, 0, 1e6,
           "box scenes: weight decay on the hash tables, this * sum(entry^2) / (T F) in the loss");
  v.Number("hash_l2_ndc", &c->hash_l2_ndc, 0, 1e6, "NDC scenes: weight decay on the hash tables");
  v.Number("hash_l2_360", &c->hash_l2_360, 0, 1e6, "360 scenes: weight decay on the hash tables");
  v.Number("finest_resolution_ndc", &c->finest_resolution_ndc, 0, 1 << 20,
           "NDC scenes: the hash grid's finest resolution, in place of fast.grid.finest_resolution (0: that one)");
  v.Choice("refine_cameras", &c->refine_cameras, {"auto", "on", "off"},
           "refine the training cameras with the field (auto: off)");
  v.Object("cameras", [&](auto& cameras) { VisitOptions(cameras, &c->cameras); });
  v.Number("pose_fit_steps", &c->pose_fit_steps, 1, 1e6, "nerf eval --refine-test-poses: steps per held-out camera");
  v.Number("pose_fit_rays", &c->pose_fit_rays, 1, 1 << 20, "nerf eval --refine-test-poses: rays per step");
}

// Adam's learning rate at `step` of a field that has run `progress` (0-1) of its budget:
// learning_rate * 0.1^(step / (1000 lrate_decay)) * budget_decay^progress, with lrate_decay_ndc in
// NDC spaces, and lrate_decay_360 (0: no step decay) and budget_decay_360 in contracted spaces.
double FastLearningRate(const FastModelConfig& config, const RaySpace& space, int64_t step, double progress);

// FastLearningRate's schedule in `space` and the options that set it, for the setup report.
SetupChoice FastLearningRateChoice(const FastModelConfig& config, const RaySpace& space);

// Whether the fast model refines `scene`'s cameras, and why (for the setup report).
bool RefinesCameras(const FastModelConfig& config, const PreparedScene& scene, std::string* reason = nullptr);

// Whether the fast model trains `scene` on random background colours per ray: RGBA scenes shown
// on white (config.random_background), opaque photos (config.random_background_opaque) except in
// a contracted space, which holds the photos' real background out to infinity (every pixel is the
// field's to explain; there is no background colour to randomise).
bool TrainsOnRandomBackgrounds(const FastModelConfig& config, const PreparedScene& scene);

// NDC scenes: x, y in [-1.5, 1.5] (other views see past the reference frame), z in [-1, 1], step
// 2 / ndc_depth_steps. Contracted (unbounded 360) scenes: the contracted cube [-2, 2]^3, step its
// diagonal / marching_steps in s. Others: a cube around the point nearest to all optical axes, its
// half-size the mean camera distance times tan(half the horizontal field of view) - what a camera
// sees at the centre's depth - and step diagonal / marching_steps.
SamplingBox MakeSamplingBox(const PreparedScene& scene, const FastModelConfig& config);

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
