// Volume rendering along one ray (nerf-pytorch's raw2outputs), forward and backward.
//
// For samples i = 0..n-1 at depths z_i with raw network outputs (r, g, b logits, density):
//   delta_i = (z_{i+1} - z_i) * |d|   (1e10 * |d| for the last sample)
//   alpha_i = 1 - exp(-relu(sigma_i + noise_i) * delta_i)                  AlphaFromDensity
//   w_i = T_i * alpha_i,  T_{i+1} = T_i * (1 - alpha_i + 1e-10),  T_0 = 1  CompositeStep
//   rgb = sum w_i sigmoid(logits_i), depth = sum w_i z_i, acc = sum w_i
//   disp = 1 / max(1e-10, depth / acc)  (0 where acc = 0: nothing on the ray, infinitely far)
//   background colour b (white: b = 1): rgb += b (1 - acc).
// The backward walks the chain of compositing steps from the far end: linear in n, no division by
// (1 - alpha) (which is 0 for opaque samples). Each step's local derivative is its functor on Jets.
#ifndef NERF_RENDERING_VOLUME_RENDERING_H_
#define NERF_RENDERING_VOLUME_RENDERING_H_

#include <algorithm>
#include <cmath>
#include <vector>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"

namespace nerf {

template <typename T>
struct RayRenderOutput {
  T rgb[3];
  T depth;
  T disp;
  T acc;
};

// Per-ray values kept by the forward pass for the backward pass.
template <typename T>
struct CompositeContext {
  std::vector<T> transmittance;  // T_i, n + 1 values
  std::vector<T> alpha;          // n
  std::vector<T> weight;         // n
  std::vector<T> colour;         // 3n, sigmoid(logits)
  std::vector<double> delta;     // n
};

// One sample composited: its opacity from its density over its delta (AlphaFromDensity), its weight
// T_i * alpha_i and the transmittance past it (CompositeStep). Every renderer and training path
// composites through this, in float, except that the fast renderer computes a wave's opacities at
// once (AlphasFromDensities, nerf/core/batch_kernels.h) before stepping through CompositeStep; the
// backward passes differentiate the two functors.
template <typename T>
struct CompositedSample {
  T alpha, weight, transmittance;
};

template <typename T>
inline CompositedSample<T> CompositeSample(T transmittance, T density, double delta) {
  CompositedSample<T> out;
  AlphaFromDensity{delta}(&density, &out.alpha);
  const T step_in[2] = {transmittance, out.alpha};
  T step_out[2];
  CompositeStep()(step_in, step_out);
  out.weight = step_out[0];
  out.transmittance = step_out[1];
  return out;
}

// raw: 4 values per sample (sample-major). z: n depths. deltas: n distances to the next sample (the
// quantity alpha uses). noise: n values or nullptr.
// background: an rgb colour seen through what the ray leaves transparent, or nullptr (black).
template <typename T>
void CompositeRayWithDeltas(const T* raw, const T* z, const double* deltas, int n, const T* noise,
                            const float* background, CompositeContext<T>* ctx,
                            RayRenderOutput<T>* out) {
  ctx->transmittance.resize(n + 1);
  ctx->alpha.resize(n);
  ctx->weight.resize(n);
  ctx->colour.resize(3 * n);
  ctx->delta.assign(deltas, deltas + n);
  ctx->transmittance[0] = T(1);
  T rgb[3] = {T(0), T(0), T(0)};
  T depth = T(0), acc = T(0);
  for (int i = 0; i < n; ++i) {
    const T sigma = noise ? raw[4 * i + 3] + noise[i] : raw[4 * i + 3];
    const CompositedSample<T> sample = CompositeSample(ctx->transmittance[i], sigma, ctx->delta[i]);
    ctx->alpha[i] = sample.alpha;
    ctx->weight[i] = sample.weight;
    ctx->transmittance[i + 1] = sample.transmittance;
    for (int c = 0; c < 3; ++c) {
      Sigmoid()(&raw[4 * i + c], &ctx->colour[3 * i + c]);
      rgb[c] += ctx->weight[i] * ctx->colour[3 * i + c];
    }
    depth += ctx->weight[i] * z[i];
    acc += ctx->weight[i];
  }
  for (int c = 0; c < 3; ++c) out->rgb[c] = background ? rgb[c] + T(background[c]) * (T(1) - acc) : rgb[c];
  out->depth = depth;
  out->acc = acc;
  using std::max;
  out->disp = ValueOf(acc) > 0 ? T(1) / max(T(1e-10), depth / acc) : T(0);
}

inline const float* WhiteOrNone(bool white_background) {
  static const float kWhite[3] = {1.0f, 1.0f, 1.0f};
  return white_background ? kWhite : nullptr;
}

template <typename T>
void CompositeRayWithDeltas(const T* raw, const T* z, const double* deltas, int n, const T* noise,
                            bool white_background, CompositeContext<T>* ctx,
                            RayRenderOutput<T>* out) {
  CompositeRayWithDeltas(raw, z, deltas, n, noise, WhiteOrNone(white_background), ctx, out);
}

// As nerf-pytorch: deltas from the depth gaps (1e10 past the last sample), times |d|.
template <typename T>
void CompositeRay(const T* raw, const T* z, int n, double direction_norm, const T* noise,
                  const float* background, CompositeContext<T>* ctx, RayRenderOutput<T>* out) {
  thread_local std::vector<double> deltas;
  deltas.resize(n);
  for (int i = 0; i < n; ++i) {
    const double gap = i + 1 < n ? ValueOf(z[i + 1]) - ValueOf(z[i]) : 1e10;
    deltas[i] = gap * direction_norm;
  }
  CompositeRayWithDeltas(raw, z, deltas.data(), n, noise, background, ctx, out);
}

template <typename T>
void CompositeRay(const T* raw, const T* z, int n, double direction_norm, const T* noise,
                  bool white_background, CompositeContext<T>* ctx, RayRenderOutput<T>* out) {
  CompositeRay(raw, z, n, direction_norm, noise, WhiteOrNone(white_background), ctx, out);
}

// d_raw (4 per sample) from d loss / d rgb and, where the loss also uses the weights themselves (a
// regulariser such as the distortion loss), d loss / d w_i (n values; nullptr: colour only, as in
// nerf-pytorch).
template <typename T>
void CompositeRayBackward(const T* raw, const T* noise, int n, const float* background,
                          const CompositeContext<T>& ctx, const T* d_rgb, const T* d_weight_direct,
                          T* d_raw) {
  // rgb_out = sum w_i c_i (+ b (1 - sum w_i)): d w_i = d_rgb . c_i (- d_rgb . b).
  const T d_acc = background ? -(d_rgb[0] * T(background[0]) + d_rgb[1] * T(background[1]) +
                                 d_rgb[2] * T(background[2]))
                             : T(0);
  T d_transmittance_next = T(0);  // d loss / d T_{i+1}; T_n feeds nothing
  for (int i = n - 1; i >= 0; --i) {
    T d_weight = d_weight_direct ? d_acc + d_weight_direct[i] : d_acc;
    for (int c = 0; c < 3; ++c) {
      d_weight += d_rgb[c] * ctx.colour[3 * i + c];
      const T d_colour = d_rgb[c] * ctx.weight[i];
      d_raw[4 * i + c] = d_colour * Derivative1(Sigmoid(), raw[4 * i + c]);
    }
    const T step_in[2] = {ctx.transmittance[i], ctx.alpha[i]};
    const T step_d_out[2] = {d_weight, d_transmittance_next};
    T step_d_in[2];
    BackpropThrough<2, 2>(CompositeStep(), step_in, step_d_out, step_d_in);
    d_transmittance_next = step_d_in[0];
    const T sigma = noise ? raw[4 * i + 3] + noise[i] : raw[4 * i + 3];
    d_raw[4 * i + 3] = step_d_in[1] * Derivative1(AlphaFromDensity{ctx.delta[i]}, sigma);
  }
}

template <typename T>
void CompositeRayBackward(const T* raw, const T* noise, int n, const float* background,
                          const CompositeContext<T>& ctx, const T* d_rgb, T* d_raw) {
  CompositeRayBackward(raw, noise, n, background, ctx, d_rgb, static_cast<const T*>(nullptr), d_raw);
}

template <typename T>
void CompositeRayBackward(const T* raw, const T* noise, int n, bool white_background,
                          const CompositeContext<T>& ctx, const T* d_rgb, T* d_raw) {
  CompositeRayBackward(raw, noise, n, WhiteOrNone(white_background), ctx, d_rgb, d_raw);
}

}  // namespace nerf

#endif  // NERF_RENDERING_VOLUME_RENDERING_H_
