// Local derivatives of the templated kernels: evaluate a functor on ceres::Jet<T, kIn> seeded with
// the identity and read off the value and the kOut x kIn Jacobian. Used by every backward pass for
// small nonlinear nodes; the cost is a few multiplies per input, nothing next to the MLP.
#ifndef NERF_CORE_JET_EVAL_H_
#define NERF_CORE_JET_EVAL_H_

#include <ceres/jet.h>

namespace nerf {

// out[kOut] = f(in), jacobian[kOut * kIn] row-major: jacobian[o * kIn + i] = d out_o / d in_i.
template <int kIn, int kOut, typename Functor, typename T>
inline void EvaluateWithJacobian(const Functor& functor, const T* in, T* out, T* jacobian) {
  using JetT = ceres::Jet<T, kIn>;
  JetT jet_in[kIn];
  JetT jet_out[kOut];
  for (int i = 0; i < kIn; ++i) jet_in[i] = JetT(in[i], i);
  functor(jet_in, jet_out);
  for (int o = 0; o < kOut; ++o) {
    out[o] = jet_out[o].a;
    for (int i = 0; i < kIn; ++i) jacobian[o * kIn + i] = jet_out[o].v[i];
  }
}

// Vector-Jacobian product: d_in[kIn] = J^T d_out for f at `in` (value discarded).
template <int kIn, int kOut, typename Functor, typename T>
inline void BackpropThrough(const Functor& functor, const T* in, const T* d_out, T* d_in) {
  T out[kOut];
  T jacobian[kOut * kIn];
  EvaluateWithJacobian<kIn, kOut>(functor, in, out, jacobian);
  for (int i = 0; i < kIn; ++i) {
    T sum = T(0);
    for (int o = 0; o < kOut; ++o) sum += jacobian[o * kIn + i] * d_out[o];
    d_in[i] = sum;
  }
}

// Scalar functor of one input: value and derivative.
template <typename Functor, typename T>
inline T Derivative1(const Functor& functor, T x, T* value = nullptr) {
  T y, dy;
  EvaluateWithJacobian<1, 1>(functor, &x, &y, &dy);
  if (value) *value = y;
  return dy;
}

}  // namespace nerf

#endif  // NERF_CORE_JET_EVAL_H_
