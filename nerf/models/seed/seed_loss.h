// The seed model's training objective on a batch of n rays, and its reverse pass:
//
//   L = sum_rays sum_channels (coarse rgb - target)^2 / (3 n) + (fine rgb - target)^2 / (3 n)
//
// rendered in training mode (perturbed depths, density noise; both drawn from per-ray streams,
// so they are the same in every precision). The fine samples' placement (sample_pdf over the
// coarse weights) is held fixed: as in nerf-pytorch, no gradient flows through it. Templated on
// the scalar: NerfTrainer::Step runs it in float on chunks of rays across both cores, and the
// tests run the whole batch in double (SeedBatchLossAndGradient) against central differences.
#ifndef NERF_MODELS_SEED_SEED_LOSS_H_
#define NERF_MODELS_SEED_SEED_LOSS_H_

#include <cstdint>
#include <vector>

#include "nerf/cameras/ray_batch.h"
#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/models/seed/nerf_renderer.h"

namespace nerf {

struct SeedLossTerms {
  double squared_error_coarse = 0, squared_error_fine = 0;  // summed over rays and channels
};

// Buffers of one thread's chunk of rays.
template <typename T>
struct SeedLossWorkspace {
  typename NerfRenderer<T>::Workspace renderer;
  std::vector<Ray<T>> rays;
  std::vector<RayRenderOutput<T>> coarse, fine;
  std::vector<T> d_coarse, d_fine;
};

// Rays [first, first + count) of `batch`: their terms of L, with their part of d L / d params
// added to grads.
template <typename T>
SeedLossTerms SeedChunkLossAndBackward(const NerfRenderer<T>& renderer, const T* params, const RayBatch& batch,
                                       int first, int count, uint64_t seed, SeedLossWorkspace<T>* ws, T* grads) {
  const bool fine = renderer.has_fine();
  const T inv_count = T(1) / T(3 * static_cast<int>(batch.rays.size()));
  ws->rays.resize(count);
  for (int r = 0; r < count; ++r) ws->rays[r] = CastRay<T>(batch.rays[first + r]);
  ws->coarse.resize(count);
  ws->fine.resize(count);
  ws->d_coarse.resize(3 * count);
  ws->d_fine.resize(3 * count);
  renderer.Forward(params, ws->rays.data(), count, &batch.ray_ids[first], seed, RenderMode{true, true}, &ws->renderer,
                   ws->coarse.data(), fine ? ws->fine.data() : nullptr);
  SeedLossTerms terms;
  for (int r = 0; r < count; ++r) {
    for (int ch = 0; ch < 3; ++ch) {
      const SquaredError loss{batch.targets[3 * (first + r) + ch]};
      T value;
      ws->d_coarse[3 * r + ch] = Derivative1(loss, ws->coarse[r].rgb[ch], &value) * inv_count;
      terms.squared_error_coarse += static_cast<double>(value);
      if (fine) {
        ws->d_fine[3 * r + ch] = Derivative1(loss, ws->fine[r].rgb[ch], &value) * inv_count;
        terms.squared_error_fine += static_cast<double>(value);
      }
    }
  }
  renderer.Backward(params, &ws->renderer, ws->d_coarse.data(), ws->d_fine.data(), grads);
  return terms;
}

// L of the whole batch, with d L / d params written to grads, serially: the reference the tests
// hold NerfTrainer::Step's parallel float pass to.
template <typename T>
double SeedBatchLossAndGradient(const NerfRenderer<T>& renderer, const T* params, const RayBatch& batch, uint64_t seed,
                                T* grads) {
  std::fill(grads, grads + renderer.n_params(), T(0));
  SeedLossWorkspace<T> ws;
  const int n = static_cast<int>(batch.rays.size());
  const SeedLossTerms terms = SeedChunkLossAndBackward(renderer, params, batch, 0, n, seed, &ws, grads);
  return (terms.squared_error_coarse + terms.squared_error_fine) / (3.0 * n);
}

}  // namespace nerf

#endif  // NERF_MODELS_SEED_SEED_LOSS_H_
