// The NeRF MLP (Mildenhall et al. 2020, Fig. 7; nerf-pytorch's NeRF module), with forward() returning
// a context that backward() takes, tiny-cuda-nn style.
//
//   trunk:  D dense layers of width W with ReLU; the position encoding is concatenated again
//           (in front) after each layer listed in `skips`.
//   heads:  use_viewdirs: sigma = linear(h); feature = linear(h); [feature, view encoding] ->
//           W/2 ReLU -> rgb logits (3). Otherwise one linear layer to 4 outputs.
//   output: raw (4 x batch): rows 0-2 rgb logits, row 3 raw density (activations are applied by
//           volume rendering, as in nerf-pytorch).
//
// Batches are column-major matrices, one sample per column, so every dense layer is one GEMM.
// Parameters and gradients live in flat buffers owned by the caller (n_params() entries): each layer
// stores its weight (out x in, column-major) then its bias, in the order trunk..., then
// feature, alpha, views, rgb (or output). Templated on the scalar so that the same code runs on float
// (training), double (tests) and ceres::Jet (the forward-mode reference in tests).
#ifndef NERF_NETWORKS_NERF_MLP_H_
#define NERF_NETWORKS_NERF_MLP_H_

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/networks/dense_layer.h"

namespace nerf {

struct NerfMlpConfig {
  int depth = 8;             // D: trunk layers
  int width = 256;           // W: trunk width (the view branch has W/2)
  std::vector<int> skips = {4};  // trunk layers after which the input is concatenated again
  bool use_viewdirs = true;  // view-dependent colour head
  int input_dims = 63;       // position encoding size (L = 10)
  int input_view_dims = 27;  // view-direction encoding size (L = 4)

  void Check() const;  // throws std::invalid_argument
};

// Layer shapes and parameter offsets; independent of the scalar type.
class NerfMlpLayout {
 public:
  explicit NerfMlpLayout(const NerfMlpConfig& config);
  const NerfMlpConfig& config() const { return config_; }
  size_t n_params() const { return n_params_; }
  // Multiply-adds per sample in the forward pass.
  size_t flops_per_sample() const;

  std::vector<DenseLayerShape> trunk;
  DenseLayerShape feature, alpha, views, rgb;  // use_viewdirs
  DenseLayerShape output;                      // !use_viewdirs

  bool IsSkip(int layer) const;

 private:
  NerfMlpConfig config_;
  size_t n_params_ = 0;
};

// PyTorch's nn.Linear default initialisation: weight and bias ~ U(-1/sqrt(in), 1/sqrt(in)).
template <typename T>
void InitializeNerfMlp(const NerfMlpLayout& layout, uint64_t seed, T* params);

template <typename T>
class NerfMlp {
 public:
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using ConstMatrixMap = Eigen::Map<const Matrix>;
  using MatrixMap = Eigen::Map<Matrix>;

  // What backward() needs from forward(); reused between calls to avoid allocation.
  struct Context {
    std::vector<Matrix> activations;  // [0] = position encoding, [i + 1] = input of trunk layer i + 1
                                      // ([D] = trunk output)
    Matrix views;                     // view encoding
    Matrix feature_views;             // [feature; views]
    Matrix view_hidden;               // post-ReLU W/2 layer
    // Scratch for backward.
    Matrix d_h, d_next, d_pre, d_small;
  };

  explicit NerfMlp(const NerfMlpLayout& layout) : layout_(layout) {}
  const NerfMlpLayout& layout() const { return layout_; }

  // pts: input_dims x B, views: input_view_dims x B (ignored without use_viewdirs). raw: 4 x B.
  void Forward(const T* params, const Matrix& pts, const Matrix& views, Context* ctx,
               Matrix* raw) const;
  // Accumulates d loss / d params into grads, given d loss / d raw (4 x B).
  void Backward(const T* params, Context* ctx, const Matrix& d_raw, T* grads) const;

 private:
  using Layer = DenseLayer<T>;

  NerfMlpLayout layout_;
};

// ---------------------------------------------------------------------------------------------
// Implementation (in the header so that any scalar type, ceres::Jet included, can be used).

inline void NerfMlpConfig::Check() const {
  if (depth < 1 || width < 2) throw std::invalid_argument("NeRF MLP needs depth >= 1, width >= 2");
  if (input_dims < 1 || (use_viewdirs && input_view_dims < 1)) {
    throw std::invalid_argument("NeRF MLP input sizes must be positive");
  }
  for (int s : skips) {
    if (s < 0 || s >= depth - 1) {
      throw std::invalid_argument("NeRF MLP skip layer " + std::to_string(s) +
                                  " must lie in [0, depth - 1)");
    }
  }
}

inline NerfMlpLayout::NerfMlpLayout(const NerfMlpConfig& config) : config_(config) {
  config.Check();
  auto add = [this](int in, int out) {
    DenseLayerShape s{in, out, n_params_};
    n_params_ += s.n_params();
    return s;
  };
  const int W = config.width;
  trunk.push_back(add(config.input_dims, W));
  for (int i = 1; i < config.depth; ++i) {
    trunk.push_back(add(IsSkip(i - 1) ? W + config.input_dims : W, W));
  }
  if (config.use_viewdirs) {
    feature = add(W, W);
    alpha = add(W, 1);
    views = add(W + config.input_view_dims, W / 2);
    rgb = add(W / 2, 3);
  } else {
    output = add(W, 4);
  }
}

inline bool NerfMlpLayout::IsSkip(int layer) const {
  for (int s : config_.skips) {
    if (s == layer) return true;
  }
  return false;
}

inline size_t NerfMlpLayout::flops_per_sample() const {
  size_t macs = 0;
  for (const DenseLayerShape& s : trunk) macs += static_cast<size_t>(s.in) * s.out;
  if (config_.use_viewdirs) {
    for (const DenseLayerShape* s : {&feature, &alpha, &views, &rgb}) {
      macs += static_cast<size_t>(s->in) * s->out;
    }
  } else {
    macs += static_cast<size_t>(output.in) * output.out;
  }
  return 2 * macs;
}

template <typename T>
void InitializeNerfMlp(const NerfMlpLayout& layout, uint64_t seed, T* params) {
  std::mt19937_64 rng(seed);
  auto init = [&](const DenseLayerShape& s) {
    std::uniform_real_distribution<double> dist(-1.0 / std::sqrt(s.in), 1.0 / std::sqrt(s.in));
    for (size_t k = 0; k < s.n_params(); ++k) params[s.offset + k] = T(dist(rng));
  };
  for (const DenseLayerShape& s : layout.trunk) init(s);
  if (layout.config().use_viewdirs) {
    for (const DenseLayerShape* s : {&layout.feature, &layout.alpha, &layout.views, &layout.rgb}) {
      init(*s);
    }
  } else {
    init(layout.output);
  }
}

template <typename T>
void NerfMlp<T>::Forward(const T* params, const Matrix& pts, const Matrix& views, Context* ctx,
                         Matrix* raw) const {
  const NerfMlpConfig& config = layout_.config();
  const Eigen::Index batch = pts.cols();
  const int W = config.width;
  ctx->activations.resize(config.depth + 1);
  ctx->activations[0] = pts;
  for (int i = 0; i < config.depth; ++i) {
    const Matrix& x = ctx->activations[i];
    Matrix& next = ctx->activations[i + 1];
    const bool skip = layout_.IsSkip(i);
    next.resize(skip ? W + config.input_dims : W, batch);
    auto y = next.bottomRows(W);
    Layer::Forward(params, layout_.trunk[i], x, y);
    Layer::ReluInPlace(y);
    if (skip) next.topRows(config.input_dims) = pts;
  }
  const Matrix& h = ctx->activations[config.depth];
  raw->resize(4, batch);
  if (!config.use_viewdirs) {
    Layer::Forward(params, layout_.output, h, *raw);
    return;
  }
  ctx->views = views;
  ctx->feature_views.resize(W + config.input_view_dims, batch);
  Layer::Forward(params, layout_.feature, h, ctx->feature_views.topRows(W));
  ctx->feature_views.bottomRows(config.input_view_dims) = views;
  ctx->view_hidden.resize(W / 2, batch);
  Layer::Forward(params, layout_.views, ctx->feature_views, ctx->view_hidden);
  Layer::ReluInPlace(ctx->view_hidden);
  Layer::Forward(params, layout_.rgb, ctx->view_hidden, raw->topRows(3));
  Layer::Forward(params, layout_.alpha, h, raw->bottomRows(1));
}

template <typename T>
void NerfMlp<T>::Backward(const T* params, Context* ctx, const Matrix& d_raw, T* grads) const {
  const NerfMlpConfig& config = layout_.config();
  const int W = config.width;
  const Matrix& h = ctx->activations[config.depth];
  Matrix& d_h = ctx->d_h;  // d loss / d trunk output
  if (!config.use_viewdirs) {
    Layer::AccumulateParamGrad(layout_.output, h, d_raw, grads);
    d_h.noalias() = Layer::Weight(params, layout_.output).transpose() * d_raw;
  } else {
    // rgb <- view_hidden
    const auto d_rgb = d_raw.topRows(3);
    Layer::AccumulateParamGrad(layout_.rgb, ctx->view_hidden, d_rgb, grads);
    Matrix& d_view_hidden = ctx->d_small;
    d_view_hidden.noalias() = Layer::Weight(params, layout_.rgb).transpose() * d_rgb;
    Layer::ReluBackwardInPlace(ctx->view_hidden, d_view_hidden);
    // view_hidden <- [feature; views]
    Layer::AccumulateParamGrad(layout_.views, ctx->feature_views, d_view_hidden, grads);
    Matrix& d_feature_views = ctx->d_pre;
    d_feature_views.noalias() = Layer::Weight(params, layout_.views).transpose() * d_view_hidden;
    const auto d_feature = d_feature_views.topRows(W);
    // feature <- h, sigma <- h
    Layer::AccumulateParamGrad(layout_.feature, h, d_feature, grads);
    d_h.noalias() = Layer::Weight(params, layout_.feature).transpose() * d_feature;
    const auto d_sigma = d_raw.bottomRows(1);
    Layer::AccumulateParamGrad(layout_.alpha, h, d_sigma, grads);
    d_h.noalias() += Layer::Weight(params, layout_.alpha).transpose() * d_sigma;
  }
  // Trunk, from the last layer down. d_h holds d loss / d activations[i + 1].
  for (int i = config.depth - 1; i >= 0; --i) {
    const Matrix& next = ctx->activations[i + 1];
    Matrix& d_pre = ctx->d_pre;
    d_pre = d_h.bottomRows(W);  // the layer's own output (the skip's copy of pts comes first)
    Layer::ReluBackwardInPlace(next.bottomRows(W), d_pre);
    Layer::AccumulateParamGrad(layout_.trunk[i], ctx->activations[i], d_pre, grads);
    if (i > 0) {
      ctx->d_next.noalias() = Layer::Weight(params, layout_.trunk[i]).transpose() * d_pre;
      d_h.swap(ctx->d_next);
    }
  }
}

}  // namespace nerf

#endif  // NERF_NETWORKS_NERF_MLP_H_
