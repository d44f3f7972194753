// The fast model's options (FastModelConfig, with their keys and help for `nerf options`) and the
// rules that follow from them and the scene: the learning-rate schedule, camera refinement, random
// backgrounds and the sampling box (defined in fast_model_setup.cc).
#ifndef NERF_MODELS_FAST_FAST_MODEL_CONFIG_H_
#define NERF_MODELS_FAST_FAST_MODEL_CONFIG_H_

#include <cstdint>
#include <string>

#include "nerf/cameras/camera_refinement.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/models/fast/fast_field.h"
#include "nerf/rendering/occupancy_grid.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {

struct FastModelConfig {
  FastFieldConfig field;
  OccupancyGridConfig occupancy;
  int marching_steps = 1024;  // samples along the sampling box's diagonal (box scenes)
  // NDC scenes: samples across the depth range z in [-1, 1]. Steps run about as fast at any count
  // (with fewer rays each: the extra samples are mostly occluded, which a step's budget counts at
  // half), so this trades PSNR against rendering time: fern after 15 minutes gained 0.32 dB from 96
  // to 192 and nothing more at 256, for 1.6x the rendering time of 96 (docs/EVIDENCE.md).
  int ndc_depth_steps = 192;
  // Contracted (360) scenes: the lattice beyond the unit cube, in contracted space, is this many
  // times coarser than inside it (the background is seen at a fraction of the subject's detail).
  double outer_lattice_scale = 4;
  int max_samples_per_ray = 1024;
  // The defaults below are a box scene's; NDC and contracted scenes, and synthetic objects, get some
  // values of their own from presets applied after the scene setup (pipeline/presets.cc).
  //
  // Target cost of a training step, in samples (the rays per step adapt: a ray costs its visible
  // samples and half of its occluded ones that were evaluated). Lego, 10 minutes: 2^17 scored above
  // both 2^18 (fewer, larger steps) and 2^16 (docs/EVIDENCE.md).
  int batch_samples = 1 << 17;
  int initial_batch_rays = 4096;
  int max_batch_rays = 1 << 16;
  // Training rays from an error map (nerf/cameras/error_map.h): this fraction of each draw in
  // proportion to the recent error of 8 x 8 pixel cells, the rest uniformly, each ray's loss weighed
  // by (p_uniform / p)^error_sampling_correction. 0: rays in shuffled epochs (RayBatchSampler).
  double error_sampling = 0;
  double error_sampling_correction = 0.6;
  double learning_rate = 1e-2;
  // Thousands of steps over which the learning rate falls 10x (0: no step decay).
  double lrate_decay = 20;
  // The learning rate also falls over the run's budget, to this fraction of its start at the end
  // (1: off). Off for box and NDC scenes, whose step decay alone scored higher on lego and fern than
  // with an exponential anneal on top (docs/EVIDENCE.md).
  double budget_decay = 1;
  // How the budget's anneal falls: "exponential" (budget_decay^progress), or "steps": three equal
  // drops at 1/2, 3/4 and 9/10 of the budget (the instant-ngp schedule of nerfacc's examples).
  std::string budget_decay_shape = "exponential";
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
  // [-1, 1]; contracted spaces: the lattice parameter s). It turns fog into surfaces, which rays then
  // cross in a few samples. 0: off, as for box scenes (synthetic objects have no fog to clear).
  double distortion_weight = 0;
  // The distortion loss acts from this step on. From the first step, while the field is still
  // uniform fog, it is cheapest to satisfy by making every ray opaque right in front of its camera,
  // and the field never recovers; 256 is the end of the occupancy grid's warm-up.
  int distortion_start_step = 256;
  // Weight decay on the hash tables: hash_l2 * sum(p^2) / (T F) added to the loss (T F: the floats
  // of a full level), applied as tiny-cuda-nn's L2 only to the entries a step's samples reach. The
  // same weight per entry at every level: on the fine levels, whose entries few rays constrain, it
  // pulls towards 0 what the views leave free. 0: off, as for box scenes: it cost lego 1 dB at 10
  // minutes (docs/EVIDENCE.md).
  double hash_l2 = 0;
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
           "a training step's cost in samples: visible ones, half the occluded ones evaluated (rays adapt)");
  v.Number("initial_batch_rays", &c->initial_batch_rays, 1, 1 << 20, "rays of the first step");
  v.Number("max_batch_rays", &c->max_batch_rays, 1, 1 << 22, "rays per step at most (>= initial_batch_rays)");
  v.Number("error_sampling", &c->error_sampling, 0, 0.99,
           "share of the training rays drawn in proportion to recent error (0: shuffled epochs)");
  v.Number("error_sampling_correction", &c->error_sampling_correction, 0, 1,
           "exponent of the error-drawn rays' loss weights (1: importance sampling, 0: none)");
  v.Number("learning_rate", &c->learning_rate, 1e-9, 10, "Adam's learning rate at the start");
  v.Number("lrate_decay", &c->lrate_decay, 0, 1e9,
           "thousands of steps over which the learning rate falls 10x (0: no step decay)");
  v.Number("budget_decay", &c->budget_decay, 1e-6, 1,
           "the learning rate also falls over the budget to this fraction at its end (1: off)");
  v.Choice("budget_decay_shape", &c->budget_decay_shape, {"exponential", "steps"},
           "how the budget's anneal falls: exponentially, or in three drops at 1/2, 3/4 and 9/10 of the budget");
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
  v.Number("distortion_weight", &c->distortion_weight, 0, 1e3, "weight of the distortion loss (0: off)");
  v.Number("distortion_start_step", &c->distortion_start_step, 0, 1e9, "the distortion loss acts from this step on");
  v.Number("hash_l2", &c->hash_l2, 0, 1e6, "weight decay on the hash tables, this * sum(entry^2) / (T F) in the loss");
  v.Choice("refine_cameras", &c->refine_cameras, {"auto", "on", "off"},
           "refine the training cameras with the field (auto: off)");
  v.Object("cameras", [&](auto& cameras) { VisitOptions(cameras, &c->cameras); });
  v.Number("pose_fit_steps", &c->pose_fit_steps, 1, 1e6, "nerf eval --refine-test-poses: steps per held-out camera");
  v.Number("pose_fit_rays", &c->pose_fit_rays, 1, 1 << 20, "nerf eval --refine-test-poses: rays per step");
}

// Adam's learning rate at `step` of a field that has run `progress` (0-1) of its budget:
// learning_rate * 0.1^(step / (1000 lrate_decay)) * budget_decay^progress (a decay of 0: no step
// decay). With budget_decay_shape "steps", progress in the exponent becomes the share of the drops
// at 1/2, 3/4 and 9/10 of the budget that the run has passed (0, 1/3, 2/3 or 1).
double FastLearningRate(const FastModelConfig& config, int64_t step, double progress);

// FastLearningRate's schedule and the options that set it, for the setup report.
SetupChoice FastLearningRateChoice(const FastModelConfig& config);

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

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_MODEL_CONFIG_H_
