// The seed NeRF model end to end for a chunk of rays: stratified coarse samples -> positional
// encoding -> coarse MLP -> volume rendering -> sample_pdf -> fine MLP -> volume rendering; and its
// reverse pass into a flat gradient buffer laid out like the parameters: [coarse MLP | fine MLP].
//
// Templated on the scalar: float for training, double and ceres::Jet in tests. Random numbers come
// from one RandomStream per ray keyed by (seed, ray id), in a fixed order (stratification, coarse
// noise, pdf sampling, fine noise), so a chunk renders the same whichever thread runs it.
#ifndef NERF_MODELS_SEED_NERF_RENDERER_H_
#define NERF_MODELS_SEED_NERF_RENDERER_H_

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "nerf/cameras/rays.h"
#include "nerf/core/options.h"
#include "nerf/core/random.h"
#include "nerf/encodings/positional_encoding.h"
#include "nerf/networks/nerf_mlp.h"
#include "nerf/rendering/sampling.h"
#include "nerf/rendering/scene_contraction.h"
#include "nerf/rendering/volume_rendering.h"

namespace nerf {

struct NerfModelConfig {
  PositionalEncodingConfig position{10, true, true, 3};  // multires = 10 -> 63 dims
  PositionalEncodingConfig direction{4, true, true, 3};  // multires_views = 4 -> 27 dims
  int depth = 8, width = 256;            // netdepth, netwidth
  int depth_fine = 8, width_fine = 256;  // netdepth_fine, netwidth_fine
  std::vector<int> skips = {4};
  bool use_viewdirs = true;
  int n_samples = 64;       // N_samples: coarse samples per ray
  int n_importance = 128;   // N_importance: extra fine samples per ray (0: coarse network only)
  bool lindisp = false;     // sample linearly in disparity rather than depth
  double raw_noise_std = 0.0;  // std of noise added to raw density while training (1e0 for LLFF)
  bool white_background = false;
  // Unbounded 360 scene (the scene's RaySpace::contracted): depths stratified in the lattice
  // parameter s of nerf/rendering/scene_contraction.h (linear in depth inside the unit cube, in disparity
  // beyond, to infinity) and points contracted before the positional encoding, as mip-NeRF 360.
  bool contract = false;

  void Check() const;  // throws InputError naming the option, std::invalid_argument for the MLPs
  NerfMlpConfig CoarseMlp() const;
  NerfMlpConfig FineMlp() const;
};

// Keys (nerf-pytorch's option names), ranges and help (nerf/core/options.h). The scene and its
// setup decide white_background and contract.
template <typename V>
void VisitOptions(V& v, NerfModelConfig* c) {
  v.Number("multires", &c->position.num_frequencies, 0, 32, "positional-encoding frequencies of positions");
  v.Number("multires_views", &c->direction.num_frequencies, 0, 32, "positional-encoding frequencies of directions");
  v.Number("netdepth", &c->depth, 1, 64, "layers of the coarse MLP");
  v.Number("netwidth", &c->width, 2, 4096, "width of the coarse MLP");
  v.Number("netdepth_fine", &c->depth_fine, 1, 64, "layers of the fine MLP");
  v.Number("netwidth_fine", &c->width_fine, 2, 4096, "width of the fine MLP");
  v.Flag("use_viewdirs", &c->use_viewdirs, "colour depends on the view direction");
  v.Number("N_samples", &c->n_samples, 2, 4096, "stratified (coarse) samples per ray");
  v.Number("N_importance", &c->n_importance, 0, 4096, "extra fine samples per ray from the coarse weights (0: coarse only)");
  v.Flag("lindisp", &c->lindisp, "sample linearly in disparity rather than depth");
  v.Number("raw_noise_std", &c->raw_noise_std, 0, 1e3, "noise added to the raw density while training");
}

// Per render call: training perturbs depths and adds density noise, evaluation does neither.
struct RenderMode {
  bool perturb = false;
  bool add_noise = false;
};

template <typename T>
class NerfRenderer {
 public:
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

  struct PassWorkspace {
    int samples_per_ray = 0;
    std::vector<T> z;      // n_rays x samples_per_ray
    std::vector<T> noise;  // same, or empty
    Matrix pts, views, raw, d_raw;
    typename NerfMlp<T>::Context mlp;
    std::vector<CompositeContext<T>> composite;  // one per ray
  };
  struct Workspace {
    int n_rays = 0;
    std::vector<double> direction_norms;
    std::vector<RandomStream> rngs;
    PassWorkspace coarse, fine;
  };

  explicit NerfRenderer(const NerfModelConfig& config);

  const NerfModelConfig& config() const { return config_; }
  size_t n_params() const { return n_params_; }
  size_t fine_offset() const { return coarse_layout_.n_params(); }
  bool has_fine() const { return config_.n_importance > 0; }
  const NerfMlpLayout& coarse_layout() const { return coarse_layout_; }
  const NerfMlpLayout* fine_layout() const { return fine_layout_.get(); }
  void Initialize(uint64_t seed, T* params) const;

  // Renders n_rays rays; `fine` may be null when there is no fine network.
  void Forward(const T* params, const Ray<T>* rays, int n_rays, const uint64_t* ray_ids,
               uint64_t seed, const RenderMode& mode, Workspace* ws, RayRenderOutput<T>* coarse,
               RayRenderOutput<T>* fine) const;
  // Accumulates into grads given d loss / d rgb (3 per ray) of each pass (d_rgb_fine ignored
  // without a fine network).
  void Backward(const T* params, Workspace* ws, const T* d_rgb_coarse, const T* d_rgb_fine,
                T* grads) const;

 private:
  void RunPass(const T* params, const NerfMlp<T>& mlp, const Ray<T>* rays, const RenderMode& mode,
               Workspace* ws, PassWorkspace* pass, RayRenderOutput<T>* out) const;
  void BackwardPass(const T* params, const NerfMlp<T>& mlp, PassWorkspace* pass, int n_rays,
                    const T* d_rgb, T* grads) const;

  NerfModelConfig config_;
  PositionalEncoding position_encoding_, direction_encoding_;
  NerfMlpLayout coarse_layout_;
  std::unique_ptr<NerfMlpLayout> fine_layout_;
  NerfMlp<T> coarse_mlp_;
  std::unique_ptr<NerfMlp<T>> fine_mlp_;
  size_t n_params_;
};

// ---------------------------------------------------------------------------------------------

inline void NerfModelConfig::Check() const {
  CheckOptionValues(*this);
  CoarseMlp().Check();
  if (n_importance > 0) FineMlp().Check();
}

inline NerfMlpConfig NerfModelConfig::CoarseMlp() const {
  NerfMlpConfig mlp;
  mlp.depth = depth;
  mlp.width = width;
  mlp.skips = skips;
  mlp.use_viewdirs = use_viewdirs;
  mlp.input_dims = PositionalEncoding(position).output_dims();
  mlp.input_view_dims = PositionalEncoding(direction).output_dims();
  return mlp;
}

inline NerfMlpConfig NerfModelConfig::FineMlp() const {
  NerfMlpConfig mlp = CoarseMlp();
  mlp.depth = depth_fine;
  mlp.width = width_fine;
  return mlp;
}

template <typename T>
NerfRenderer<T>::NerfRenderer(const NerfModelConfig& config)
    : config_((config.Check(), config)),
      position_encoding_(config.position),
      direction_encoding_(config.direction),
      coarse_layout_(config.CoarseMlp()),
      coarse_mlp_(coarse_layout_) {
  n_params_ = coarse_layout_.n_params();
  if (config.n_importance > 0) {
    fine_layout_ = std::make_unique<NerfMlpLayout>(config.FineMlp());
    fine_mlp_ = std::make_unique<NerfMlp<T>>(*fine_layout_);
    n_params_ += fine_layout_->n_params();
  }
}

template <typename T>
void NerfRenderer<T>::Initialize(uint64_t seed, T* params) const {
  InitializeNerfMlp(coarse_layout_, seed, params);
  if (fine_layout_) InitializeNerfMlp(*fine_layout_, seed + 1, params + fine_offset());
}

template <typename T>
void NerfRenderer<T>::Forward(const T* params, const Ray<T>* rays, int n_rays,
                              const uint64_t* ray_ids, uint64_t seed, const RenderMode& mode,
                              Workspace* ws, RayRenderOutput<T>* coarse,
                              RayRenderOutput<T>* fine) const {
  ws->n_rays = n_rays;
  ws->direction_norms.resize(n_rays);
  ws->rngs.clear();
  const int nc = config_.n_samples;
  ws->coarse.samples_per_ray = nc;
  ws->coarse.z.resize(static_cast<size_t>(n_rays) * nc);
  std::vector<double> depths(nc);
  for (int r = 0; r < n_rays; ++r) {
    ws->rngs.emplace_back(seed, ray_ids[r]);
    const Ray<T>& ray = rays[r];
    double norm2 = 0;
    for (int k = 0; k < 3; ++k) norm2 += ValueOf(ray.direction[k]) * ValueOf(ray.direction[k]);
    ws->direction_norms[r] = std::sqrt(norm2);
    if (config_.contract) {
      // Stratified in s from the near distance to (just short of) infinity, then s -> depth.
      const float origin[3] = {static_cast<float>(ValueOf(ray.origin[0])), static_cast<float>(ValueOf(ray.origin[1])),
                               static_cast<float>(ValueOf(ray.origin[2]))};
      const float unit_direction[3] = {
          static_cast<float>(ValueOf(ray.direction[0]) / ws->direction_norms[r]),
          static_cast<float>(ValueOf(ray.direction[1]) / ws->direction_norms[r]),
          static_cast<float>(ValueOf(ray.direction[2]) / ws->direction_norms[r])};
      const double inner = UnitCubeExit(origin, unit_direction);
      const double s_near = UnboundedRayParameter(ValueOf(ray.near) * ws->direction_norms[r], inner);
      StratifiedDepths(s_near, inner + 1.0 - 1e-3, nc, false, mode.perturb, &ws->rngs[r], depths.data());
      for (double& z : depths) {
        UnboundedRayDistance{inner}(&z, &z);
        z /= ws->direction_norms[r];
      }
    } else {
      StratifiedDepths(ValueOf(ray.near), ValueOf(ray.far), nc, config_.lindisp, mode.perturb,
                       &ws->rngs[r], depths.data());
    }
    for (int s = 0; s < nc; ++s) ws->coarse.z[static_cast<size_t>(r) * nc + s] = T(depths[s]);
  }
  RunPass(params, coarse_mlp_, rays, mode, ws, &ws->coarse, coarse);
  if (!has_fine()) return;

  // Fine depths: sample_pdf over the coarse weights (gradient stopped), merged with the coarse ones.
  const int nf = config_.n_importance;
  const int n_all = nc + nf;
  ws->fine.samples_per_ray = n_all;
  ws->fine.z.resize(static_cast<size_t>(n_rays) * n_all);
  std::vector<double> mids(nc - 1), weights(std::max(0, nc - 2)), merged(n_all);
  for (int r = 0; r < n_rays; ++r) {
    const T* z = &ws->coarse.z[static_cast<size_t>(r) * nc];
    const std::vector<T>& w = ws->coarse.composite[r].weight;
    for (int s = 0; s + 1 < nc; ++s) mids[s] = 0.5 * (ValueOf(z[s]) + ValueOf(z[s + 1]));
    for (int s = 1; s + 1 < nc; ++s) weights[s - 1] = ValueOf(w[s]);
    for (int s = 0; s < nc; ++s) merged[s] = ValueOf(z[s]);
    SamplePdf(mids.data(), weights.data(), nc - 2, nf, !mode.perturb, &ws->rngs[r],
              merged.data() + nc);
    std::sort(merged.begin(), merged.end());
    for (int s = 0; s < n_all; ++s) ws->fine.z[static_cast<size_t>(r) * n_all + s] = T(merged[s]);
  }
  RunPass(params + fine_offset(), *fine_mlp_, rays, mode, ws, &ws->fine, fine);
}

template <typename T>
void NerfRenderer<T>::RunPass(const T* params, const NerfMlp<T>& mlp, const Ray<T>* rays,
                              const RenderMode& mode, Workspace* ws, PassWorkspace* pass,
                              RayRenderOutput<T>* out) const {
  const int n_rays = ws->n_rays;
  const int n = pass->samples_per_ray;
  const Eigen::Index batch = static_cast<Eigen::Index>(n_rays) * n;
  pass->pts.resize(position_encoding_.output_dims(), batch);
  pass->views.resize(config_.use_viewdirs ? direction_encoding_.output_dims() : 0, batch);
  std::vector<T> view_code(direction_encoding_.output_dims());
  for (int r = 0; r < n_rays; ++r) {
    const Ray<T>& ray = rays[r];
    if (config_.use_viewdirs) direction_encoding_(ray.viewdir, view_code.data());
    for (int s = 0; s < n; ++s) {
      const Eigen::Index col = static_cast<Eigen::Index>(r) * n + s;
      const T z = pass->z[col];
      T point[3];
      PointOnRay(ray, z, point);
      if (config_.contract) {
        const T world[3] = {point[0], point[1], point[2]};
        ContractPoint()(world, point);
      }
      position_encoding_(point, &pass->pts(0, col));
      if (config_.use_viewdirs) {
        std::copy(view_code.begin(), view_code.end(), &pass->views(0, col));
      }
    }
  }
  mlp.Forward(params, pass->pts, pass->views, &pass->mlp, &pass->raw);

  const bool noisy = mode.add_noise && config_.raw_noise_std > 0;
  pass->noise.resize(noisy ? batch : 0);
  pass->composite.resize(n_rays);
  for (int r = 0; r < n_rays; ++r) {
    const size_t first = static_cast<size_t>(r) * n;
    if (noisy) {
      for (int s = 0; s < n; ++s) pass->noise[first + s] = T(config_.raw_noise_std * ws->rngs[r].Normal());
    }
    CompositeRay(pass->raw.data() + 4 * first, &pass->z[first], n, ws->direction_norms[r],
                 noisy ? &pass->noise[first] : static_cast<const T*>(nullptr),
                 config_.white_background, &pass->composite[r], &out[r]);
  }
}

template <typename T>
void NerfRenderer<T>::Backward(const T* params, Workspace* ws, const T* d_rgb_coarse,
                               const T* d_rgb_fine, T* grads) const {
  BackwardPass(params, coarse_mlp_, &ws->coarse, ws->n_rays, d_rgb_coarse, grads);
  if (has_fine()) {
    BackwardPass(params + fine_offset(), *fine_mlp_, &ws->fine, ws->n_rays, d_rgb_fine,
                 grads + fine_offset());
  }
}

template <typename T>
void NerfRenderer<T>::BackwardPass(const T* params, const NerfMlp<T>& mlp, PassWorkspace* pass,
                                   int n_rays, const T* d_rgb, T* grads) const {
  const int n = pass->samples_per_ray;
  pass->d_raw.resize(4, static_cast<Eigen::Index>(n_rays) * n);
  for (int r = 0; r < n_rays; ++r) {
    const size_t first = static_cast<size_t>(r) * n;
    CompositeRayBackward(pass->raw.data() + 4 * first,
                         pass->noise.empty() ? static_cast<const T*>(nullptr) : &pass->noise[first], n,
                         config_.white_background, pass->composite[r], d_rgb + 3 * r,
                         pass->d_raw.data() + 4 * first);
  }
  mlp.Backward(params, &pass->mlp, pass->d_raw, grads);
}

}  // namespace nerf

#endif  // NERF_MODELS_SEED_NERF_RENDERER_H_
