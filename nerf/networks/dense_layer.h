// One dense layer y = W x + b on column-major batches (one sample per column), and the pieces of
// its backward pass: the building blocks of both MLPs (nerf/networks/mlp.h, nerf/networks/nerf_mlp.h).
//
// A layer's parameters sit in a caller-owned flat buffer at `offset`: the weight (out x in,
// column-major) then the bias (out). Templated on the scalar for float, double and ceres::Jet.
#ifndef NERF_NETWORKS_DENSE_LAYER_H_
#define NERF_NETWORKS_DENSE_LAYER_H_

#include <Eigen/Core>
#include <cstddef>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"

namespace nerf {

struct DenseLayerShape {
  int in = 0;
  int out = 0;
  size_t offset = 0;  // into the flat parameter buffer
  size_t n_params() const { return static_cast<size_t>(in) * out + out; }
};

template <typename T>
struct DenseLayer {
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;

  static Eigen::Map<const Matrix> Weight(const T* params, const DenseLayerShape& s) {
    return Eigen::Map<const Matrix>(params + s.offset, s.out, s.in);
  }
  static Eigen::Map<const Vector> Bias(const T* params, const DenseLayerShape& s) {
    return Eigen::Map<const Vector>(params + s.offset + static_cast<size_t>(s.in) * s.out, s.out);
  }
  // y = W x + b.
  template <typename In, typename Out>
  static void Forward(const T* params, const DenseLayerShape& s, const In& x, Out&& y) {
    y.noalias() = Weight(params, s) * x;
    y.colwise() += Bias(params, s);
  }
  // grads_W += d_y x^T, grads_b += rowsum(d_y).
  template <typename In, typename DOut>
  static void AccumulateParamGrad(const DenseLayerShape& s, const In& x, const DOut& d_y, T* grads) {
    Eigen::Map<Matrix>(grads + s.offset, s.out, s.in).noalias() += d_y * x.transpose();
    Eigen::Map<Vector>(grads + s.offset + static_cast<size_t>(s.in) * s.out, s.out) += d_y.rowwise().sum();
  }
  // d_x = W^T d_y.
  template <typename DOut, typename DIn>
  static void InputGrad(const T* params, const DenseLayerShape& s, const DOut& d_y, DIn&& d_x) {
    d_x.noalias() = Weight(params, s).transpose() * d_y;
  }
  template <typename M>
  static void ReluInPlace(M&& m) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      for (Eigen::Index i = 0; i < m.rows(); ++i) Relu()(&m(i, j), &m(i, j));
    }
  }
  // d *= relu'(y) where y is the post-ReLU value: relu'(relu(x)) = relu'(x) with relu'(0) = 0,
  // taken from the functor on Jets.
  template <typename P, typename D>
  static void ReluBackwardInPlace(const P& post, D&& d) {
    for (Eigen::Index j = 0; j < d.cols(); ++j) {
      for (Eigen::Index i = 0; i < d.rows(); ++i) d(i, j) *= Derivative1(Relu(), post(i, j));
    }
  }
};

}  // namespace nerf

#endif  // NERF_NETWORKS_DENSE_LAYER_H_
