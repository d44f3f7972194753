// The fast model's training objective on one step's samples, and its reverse pass:
//
//   L = sum_rays w_ray sum_channels (rgb - target)^2 / (3 n_rays)        (unweighted: the MSE the step reports)
//     + distortion_weight / n_rays * sum_rays w_ray distortion(weights)  (nerf/rendering/distortion_loss.h)
//
// w_ray: the ray's loss weight (FastSamples::ray_weights; 1 unless the rays were drawn from an error
// map, nerf/cameras/error_map.h).
//
// rgb: the ray's samples composited (nerf/rendering/volume_rendering.h) on its background. The samples'
// geometry (FastSamples) is fixed for the step: marching, the occupancy grid and the dropping of
// occluded samples choose the samples but are not differentiated. Templated on the scalar:
// FastModel::Step runs it in float on chunks of rays across both cores, and the tests run the
// whole batch in double (FastBatchLossAndGradient) against central differences.
#ifndef NERF_MODELS_FAST_FAST_LOSS_H_
#define NERF_MODELS_FAST_FAST_LOSS_H_

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <vector>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/models/fast/fast_field.h"
#include "nerf/rendering/distortion_loss.h"
#include "nerf/rendering/volume_rendering.h"

namespace nerf {

// One step's samples, ray by ray (ray r owns samples offsets[r] .. offsets[r + 1]).
struct FastSamples {
  std::vector<int> counts;      // per ray
  std::vector<size_t> offsets;  // n_rays + 1
  std::vector<float> t;           // per sample: ray parameter
  std::vector<float> deltas;      // per sample: the length it stands for (alpha = 1 - exp(-sigma delta))
  std::vector<float> positions;   // 3 per sample: grid coordinates in [0, 1]^3
  std::vector<float> directions;  // 3 per sample: unit view direction
  std::vector<float> targets;      // 3 per ray: the pixel seen on the ray's background
  std::vector<float> backgrounds;  // 3 per ray, or empty: composited on black
  // Distortion loss: per sample, its lattice distance and the lattice step in the loss's units;
  // empty distances: no distortion term.
  std::vector<float> distortion_distance;
  float distortion_width = 0;
  double distortion_weight = 0;  // per ray, before the 1 / n_rays
  std::vector<float> ray_weights;  // per ray, or empty: every ray weighs 1

  int n_rays() const { return static_cast<int>(counts.size()); }
  size_t n_samples() const { return offsets.empty() ? 0 : offsets.back(); }
};

struct FastLossTerms {
  double squared_error = 0;  // summed over rays and channels, without the ray weights
  double distortion = 0;     // summed over rays, without the ray weights or distortion_weight
  // The same sums with each ray's terms weighed by its ray weight (what L holds).
  double weighted_squared_error = 0, weighted_distortion = 0;
};

// Buffers of one thread's chunk of rays.
template <typename T>
struct FastLossWorkspace {
  typename FastField<T>::Context ctx;
  typename FastField<T>::Matrix d_features;
  std::vector<T> raw, d_raw, z, d_weight;
  std::vector<double> deltas;
  std::vector<float> widths;
  CompositeContext<T> composite;
};

// Rays [r0, r1) of `samples`, whose samples' hash-grid features (dims x count, sample-major) are
// `features`: forward through the MLPs and compositing to their terms of L, then backward. Adds
// the MLP part of d L / d params to `grads` (if not null) and leaves d L / d features in ws->d_features (the
// hash scatter is the caller's, so that it can be split by level). d_sh (if not null; 16 per ray,
// indexed by ray) receives d L / d SH4(view direction) of each ray of the chunk, summed over its
// samples (camera refinement). ray_squared_errors (if not null; indexed by ray) receives each ray's
// squared error summed over the channels, unweighted (the error map's record).
template <typename T>
FastLossTerms FastChunkLossAndBackward(const FastField<T>& field, const T* params, const FastSamples& samples, int r0,
                                       int r1, const Eigen::Ref<const typename FastField<T>::Matrix>& features,
                                       FastLossWorkspace<T>* ws, T* grads, T* d_sh = nullptr,
                                       float* ray_squared_errors = nullptr) {
  const size_t s0 = samples.offsets[r0], count = samples.offsets[r1] - s0;
  const T inv_count = T(1) / T(3 * samples.n_rays());
  const T distortion_scale = T(samples.distortion_weight / samples.n_rays());
  const bool distortion_on = !samples.distortion_distance.empty();
  ws->raw.resize(4 * count);
  ws->d_raw.assign(4 * count, T(0));
  if (count > 0) {
    ws->ctx.features = features;
    field.ForwardFromFeatures(params, &samples.directions[3 * s0], count, &ws->ctx, ws->raw.data());
  }
  FastLossTerms terms;
  for (int r = r0; r < r1; ++r) {
    const size_t first = samples.offsets[r], local = first - s0;
    const int n = samples.counts[r];
    const float* background = samples.backgrounds.empty() ? nullptr : &samples.backgrounds[3 * r];
    // data() + offset: a ray may have no samples, and the buffers be empty (&v[0] is then undefined).
    ws->z.assign(samples.t.data() + first, samples.t.data() + first + n);
    ws->deltas.assign(samples.deltas.data() + first, samples.deltas.data() + first + n);
    RayRenderOutput<T> out;
    CompositeRayWithDeltas(ws->raw.data() + 4 * local, ws->z.data(), ws->deltas.data(), n, static_cast<const T*>(nullptr),
                           background, &ws->composite, &out);
    const T ray_weight = samples.ray_weights.empty() ? T(1) : T(samples.ray_weights[r]);
    T d_rgb[3];
    double ray_error = 0;
    for (int ch = 0; ch < 3; ++ch) {
      T value;
      d_rgb[ch] = Derivative1(SquaredError{samples.targets[3 * r + ch]}, out.rgb[ch], &value) * inv_count * ray_weight;
      ray_error += static_cast<double>(value);
    }
    terms.squared_error += ray_error;
    terms.weighted_squared_error += static_cast<double>(ray_weight) * ray_error;
    if (ray_squared_errors != nullptr) ray_squared_errors[r] = static_cast<float>(ray_error);
    const T* d_weight = nullptr;
    if (distortion_on && n > 0) {
      ws->d_weight.resize(n);
      ws->widths.assign(n, samples.distortion_width);
      const T distortion = DistortionLossWithGradient(ws->composite.weight.data(), &samples.distortion_distance[first],
                                                      ws->widths.data(), n, ws->d_weight.data());
      for (T& d : ws->d_weight) d *= distortion_scale * ray_weight;
      terms.distortion += static_cast<double>(distortion);
      terms.weighted_distortion += static_cast<double>(ray_weight * distortion);
      d_weight = ws->d_weight.data();
    }
    CompositeRayBackward(ws->raw.data() + 4 * local, static_cast<const T*>(nullptr), n, background, ws->composite,
                         d_rgb, d_weight, ws->d_raw.data() + 4 * local);
  }
  if (count > 0) field.Backward(params, &ws->ctx, ws->d_raw.data(), grads, &ws->d_features);
  if (d_sh != nullptr) {
    const int geo = field.layout().config().density_outputs;
    for (int r = r0; r < r1; ++r) {
      T* out = d_sh + SphericalHarmonics4::kOutputs * r;
      std::fill(out, out + SphericalHarmonics4::kOutputs, T(0));
      for (size_t i = samples.offsets[r] - s0; i < samples.offsets[r + 1] - s0; ++i) {
        for (int k = 0; k < SphericalHarmonics4::kOutputs; ++k) out[k] += ws->ctx.d_colour_in(geo + k, i);
      }
    }
  }
  return terms;
}

// L (see the top of this file) from its terms.
inline double FastObjective(const FastLossTerms& terms, const FastSamples& samples) {
  return terms.weighted_squared_error / (3.0 * samples.n_rays()) +
         samples.distortion_weight / samples.n_rays() * terms.weighted_distortion;
}

// The whole batch's terms of L, with d L / d params written to grads: the hash encoding (its levels
// weighed by `level_weights`, FastField::WeighLevels), FastChunkLossAndBackward on all rays at once
// and the hash scatter, serially. The reference the tests hold FastModel::Step's parallel float
// pass to.
template <typename T>
FastLossTerms FastBatchLossAndGradient(const FastFieldLayout& layout, const T* params, const FastSamples& samples,
                                       T* grads, const std::vector<float>& level_weights = {}) {
  FastField<T> field(layout);
  field.set_level_weights(level_weights);
  const int dims = layout.grid().config().output_dims();
  const size_t n = samples.n_samples();
  typename FastField<T>::Matrix features(dims, n);
  layout.grid().Forward(params, samples.positions.data(), n, features.data());
  field.WeighLevels(features.data(), n);
  std::fill(grads, grads + layout.n_params(), T(0));
  FastLossWorkspace<T> ws;
  const FastLossTerms terms = FastChunkLossAndBackward(field, params, samples, 0, samples.n_rays(), features, &ws, grads);
  field.WeighLevels(ws.d_features.data(), n);
  if (n > 0) layout.grid().Backward(samples.positions.data(), n, ws.d_features.data(), grads, 0, 1);
  return terms;
}

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_LOSS_H_
