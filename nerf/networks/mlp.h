// A plain fully connected network: ReLU on hidden layers, linear output, forward() filling a context
// that backward() takes. Batches are column-major (one sample per column) so each layer is one GEMM:
// DenseLayer's Eigen expressions for double and Jets, the register-tiled kernels of
// nerf/networks/dense_kernels.h for float (the fast field's training and rendering path).
// Parameters and gradients live in caller-owned flat buffers: per layer, weight (out x in,
// column-major) then bias. Templated on the scalar for Jet tests.
#ifndef NERF_NETWORKS_MLP_H_
#define NERF_NETWORKS_MLP_H_

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/networks/dense_kernels.h"
#include "nerf/networks/dense_layer.h"

namespace nerf {

class MlpLayout {
 public:
  // widths = {in, hidden..., out}.
  explicit MlpLayout(std::vector<int> widths);
  const std::vector<int>& widths() const { return widths_; }
  int n_layers() const { return static_cast<int>(widths_.size()) - 1; }
  size_t n_params() const { return offsets_.back(); }
  size_t offset(int layer) const { return offsets_[layer]; }
  DenseLayerShape shape(int layer) const { return {widths_[layer], widths_[layer + 1], offsets_[layer]}; }
  size_t flops_per_sample() const;

 private:
  std::vector<int> widths_;
  std::vector<size_t> offsets_;
};

// PyTorch nn.Linear default: U(-1/sqrt(in), 1/sqrt(in)) for weights and biases.
template <typename T>
void InitializeMlp(const MlpLayout& layout, uint64_t seed, T* params) {
  std::mt19937_64 rng(seed);
  for (int l = 0; l < layout.n_layers(); ++l) {
    const int in = layout.widths()[l], out = layout.widths()[l + 1];
    std::uniform_real_distribution<double> dist(-1.0 / std::sqrt(in), 1.0 / std::sqrt(in));
    for (size_t k = 0; k < static_cast<size_t>(in) * out + out; ++k) {
      params[layout.offset(l) + k] = T(dist(rng));
    }
  }
}

template <typename T>
class Mlp {
 public:
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  struct Context {
    const Matrix* input = nullptr;    // Forward's input, not copied: it must stay until Backward
    std::vector<Matrix> activations;  // [l] for l >= 1: input of layer l (post-ReLU); [0] unused
    Matrix d_a, d_b;
  };

  // precision: of the float path's products (nerf/networks/dense_kernels.h); doubles and Jets are exact.
  explicit Mlp(const MlpLayout& layout, DensePrecision precision = DensePrecision::kFp32)
      : layout_(layout), precision_(precision) {}
  const MlpLayout& layout() const { return layout_; }

  // input: widths[0] x B, kept by reference in ctx for Backward; output: widths.back() x B.
  void Forward(const T* params, const Matrix& input, Context* ctx, Matrix* output) const {
    const int n = layout_.n_layers();
    ctx->activations.resize(n);
    ctx->input = &input;
    for (int l = 0; l < n; ++l) {
      Matrix& y = l + 1 < n ? ctx->activations[l + 1] : *output;
      const Matrix& x = LayerInput(*ctx, l);
      const DenseLayerShape s = layout_.shape(l);
      if constexpr (std::is_same_v<T, float>) {
        y.resize(s.out, x.cols());
        DenseApply(params + s.offset, params + s.offset + static_cast<size_t>(s.in) * s.out, s.out, s.in,
                   x.data(), x.cols(), l + 1 < n ? DenseEpilogue::kRelu : DenseEpilogue::kNone, nullptr,
                   y.data(), precision_);
      } else {
        Layer::Forward(params, s, x, y);
        if (l + 1 < n) Layer::ReluInPlace(y);
      }
    }
  }

  // output = Forward's output, forward only: nothing is kept for Backward. For float the layers run as
  // one DenseChainApply (the same numbers as Forward, without the hidden activations in memory);
  // other scalars go through Forward with scratch as its context.
  void Infer(const T* params, const Matrix& input, Context* scratch, Matrix* output) const {
    if constexpr (std::is_same_v<T, float>) {
      const int n = layout_.n_layers();
      thread_local std::vector<DenseChainLayer> layers;
      layers.resize(n);
      for (int l = 0; l < n; ++l) {
        const DenseLayerShape s = layout_.shape(l);
        layers[l] = {params + s.offset, params + s.offset + static_cast<size_t>(s.in) * s.out, s.in, s.out};
      }
      output->resize(layout_.widths().back(), input.cols());
      DenseChainApply(layers.data(), n, input.data(), input.cols(), output->data(), precision_);
    } else {
      Forward(params, input, scratch, output);
    }
  }

  // Accumulates d loss / d params into grads (null: not wanted); d_input (optional) receives d loss /
  // d input.
  void Backward(const T* params, Context* ctx, const Matrix& d_output, T* grads,
                Matrix* d_input) const {
    const int n = layout_.n_layers();
    const Matrix* d_y = &d_output;
    for (int l = n - 1; l >= 0; --l) {
      const Matrix& x = LayerInput(*ctx, l);
      const DenseLayerShape s = layout_.shape(l);
      if (grads == nullptr) {
      } else if constexpr (std::is_same_v<T, float>) {
        DenseAccumulateParamGrad(d_y->data(), s.out, x.data(), s.in, x.cols(), grads + s.offset,
                                 grads + s.offset + static_cast<size_t>(s.in) * s.out, precision_);
      } else {
        Layer::AccumulateParamGrad(s, x, *d_y, grads);
      }
      if (l == 0 && d_input == nullptr) break;
      Matrix& d_x = l == 0 ? *d_input : (d_y == &ctx->d_a ? ctx->d_b : ctx->d_a);
      if constexpr (std::is_same_v<T, float>) {
        d_x.resize(s.in, x.cols());
        DenseInputGrad(params + s.offset, s.out, s.in, d_y->data(), x.cols(), l > 0 ? x.data() : nullptr,
                       d_x.data(), precision_);
      } else {
        Layer::InputGrad(params, s, *d_y, d_x);
        if (l > 0) Layer::ReluBackwardInPlace(x, d_x);
      }
      d_y = &d_x;
    }
  }

 private:
  using Layer = DenseLayer<T>;
  static const Matrix& LayerInput(const Context& ctx, int l) { return l == 0 ? *ctx.input : ctx.activations[l]; }
  MlpLayout layout_;
  DensePrecision precision_;
};

inline MlpLayout::MlpLayout(std::vector<int> widths) : widths_(std::move(widths)) {
  if (widths_.size() < 2) throw std::invalid_argument("an MLP needs at least input and output widths");
  offsets_.push_back(0);
  for (size_t l = 0; l + 1 < widths_.size(); ++l) {
    if (widths_[l] < 1 || widths_[l + 1] < 1) throw std::invalid_argument("MLP widths must be >= 1");
    offsets_.push_back(offsets_.back() + static_cast<size_t>(widths_[l]) * widths_[l + 1] +
                       widths_[l + 1]);
  }
}

inline size_t MlpLayout::flops_per_sample() const {
  size_t macs = 0;
  for (size_t l = 0; l + 1 < widths_.size(); ++l) macs += static_cast<size_t>(widths_[l]) * widths_[l + 1];
  return 2 * macs;
}

}  // namespace nerf

#endif  // NERF_NETWORKS_MLP_H_
