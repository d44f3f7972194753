// The differentiable scalar kernels of NeRF, each written once as a functor templated on the scalar
// type, in the style of Ceres cost functors:
//
//   template <typename T> void operator()(const T* in, T* out) const;
//
// The value path instantiates them with float or double. Their derivatives come from instantiating
// the same functor with ceres::Jet (see jet_eval.h): there is no hand-written derivative to get wrong.
//
// Where the textbook formula loses precision or produces NaN in a derivative, a stable form is used
// and the test that needed it is named beside it (kernels_test.cc).
#ifndef NERF_CORE_KERNELS_H_
#define NERF_CORE_KERNELS_H_

#include <ceres/jet.h>

#include <cmath>

namespace nerf {

// The value part of a float, double or Jet (for branching and for stopping gradients).
inline float ValueOf(float x) { return x; }
inline double ValueOf(double x) { return x; }
template <typename T, int N>
T ValueOf(const ceres::Jet<T, N>& x) {
  return x.a;
}

// relu(x) = max(x, 0), with derivative 0 at x = 0 (as PyTorch).
struct Relu {
  template <typename T>
  void operator()(const T* x, T* y) const {
    y[0] = ValueOf(x[0]) > 0 ? x[0] : T(0);
  }
};

// sigmoid(x) = 1 / (1 + exp(-x)). For x << 0 the textbook form gives exp(-x) = inf and its Jet
// derivative inf / inf^2 = NaN; the branch evaluates exp(x) / (1 + exp(x)) there instead
// (KernelsStability.SigmoidOfHugeLogits).
struct Sigmoid {
  template <typename T>
  void operator()(const T* x, T* y) const {
    using std::exp;
    if (ValueOf(x[0]) >= 0) {
      y[0] = T(1) / (T(1) + exp(-x[0]));
    } else {
      const T e = exp(x[0]);
      y[0] = e / (T(1) + e);
    }
  }
};

// Opacity of one sample: alpha = 1 - exp(-relu(sigma) * delta), with sigma the raw density (noise
// already added) and delta the scaled distance to the next sample. Computed as -expm1(-x): the
// textbook form rounds to 0 in float for sigma * delta < 6e-8 (KernelsStability.AlphaOfTinyDensity).
struct AlphaFromDensity {
  double delta;
  template <typename T>
  void operator()(const T* raw_sigma, T* alpha) const {
    using std::expm1;
    T sigma;
    Relu()(raw_sigma, &sigma);
    alpha[0] = -expm1(-sigma * T(delta));
  }
};

// One compositing step along a ray: from the transmittance T_i reaching sample i and its opacity
// alpha_i, the sample's weight w_i = T_i * alpha_i and the transmittance past it,
// T_{i+1} = T_i * (1 - alpha_i + 1e-10) (nerf-pytorch's cumprod with its 1e-10).
struct CompositeStep {
  template <typename T>
  void operator()(const T* in, T* out) const {
    const T& transmittance = in[0];
    const T& alpha = in[1];
    out[0] = transmittance * alpha;
    out[1] = transmittance * (T(1) - alpha + T(1e-10));
  }
};

// NDC ray (Mildenhall et al. 2020, appendix C) for a forward-facing scene: the ray is moved to the
// near plane z = -near and mapped so that the near plane lands on z = -1 and infinity on z = +1.
// in = (o, d), out = (o', d'). |d_z| is kept above 1e-6 so that rays almost parallel to the image
// plane stay finite (KernelsStability.NdcOfGrazingRays); such rays see nothing of the scene anyway.
struct NdcRay {
  double width, height, fx, fy, near;
  template <typename T>
  void operator()(const T* in, T* out) const {
    T o[3] = {in[0], in[1], in[2]};
    T d[3] = {in[3], in[4], in[5]};
    const double kMinDz = 1e-6;
    if (ValueOf(d[2]) > -kMinDz && ValueOf(d[2]) <= 0) d[2] = T(-kMinDz);
    if (ValueOf(d[2]) < kMinDz && ValueOf(d[2]) > 0) d[2] = T(kMinDz);
    const T t = -(T(near) + o[2]) / d[2];
    for (int k = 0; k < 3; ++k) o[k] = o[k] + t * d[k];
    const T ax = T(-2.0 * fx / width), ay = T(-2.0 * fy / height);
    out[0] = ax * o[0] / o[2];
    out[1] = ay * o[1] / o[2];
    out[2] = T(1) + T(2 * near) / o[2];
    out[3] = ax * (d[0] / d[2] - o[0] / o[2]);
    out[4] = ay * (d[1] / d[2] - o[1] / o[2]);
    out[5] = T(-2 * near) / o[2];
  }
};

// Squared error of one colour channel.
struct SquaredError {
  double target;
  template <typename T>
  void operator()(const T* prediction, T* error) const {
    const T diff = prediction[0] - T(target);
    error[0] = diff * diff;
  }
};

}  // namespace nerf

#endif  // NERF_CORE_KERNELS_H_
