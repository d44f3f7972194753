// Shared by the nerf tests: gradient checks of templated functors against numeric differences with
// ceres::GradientChecker, and relative-error helpers.
#ifndef NERF_CORE_TEST_HELPERS_H_
#define NERF_CORE_TEST_HELPERS_H_

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace nerf {

// Wraps a kernel functor (void operator()(const T*, T*)) as a Ceres cost functor.
template <typename Functor>
struct AsCostFunctor {
  Functor functor;
  template <typename T>
  bool operator()(const T* in, T* out) const {
    functor(in, out);
    return true;
  }
};

// Checks the Jet Jacobian of `functor` at `x` against Ceres' central numeric differences
// (NumericDiffCostFunction with Ridders' extrapolation). ceres::GradientChecker would do the same,
// but its ProbeResults pass Eigen objects across the library boundary, which crashes when the
// library and this build were compiled for different SIMD widths (-march=native); these two cost
// functions are header templates, compiled here.
template <int kIn, int kOut, typename Functor>
void ExpectJetMatchesNumericDiff(const Functor& functor, std::vector<double> x,
                                 double relative_precision = 1e-7) {
  ceres::AutoDiffCostFunction<AsCostFunctor<Functor>, kOut, kIn> autodiff(
      new AsCostFunctor<Functor>{functor});
  ceres::NumericDiffOptions options;
  ceres::NumericDiffCostFunction<AsCostFunctor<Functor>, ceres::RIDDERS, kOut, kIn> numeric(
      new AsCostFunctor<Functor>{functor}, ceres::TAKE_OWNERSHIP, kOut, options);
  const double* parameters[] = {x.data()};
  double value_a[kOut], value_n[kOut], jacobian_a[kOut * kIn], jacobian_n[kOut * kIn];
  double* jacobians_a[] = {jacobian_a};
  double* jacobians_n[] = {jacobian_n};
  ASSERT_TRUE(autodiff.Evaluate(parameters, value_a, jacobians_a));
  ASSERT_TRUE(numeric.Evaluate(parameters, value_n, jacobians_n));
  double scale = 0;
  for (double v : jacobian_a) scale = std::max(scale, std::abs(v));
  for (int k = 0; k < kOut * kIn; ++k) {
    EXPECT_NEAR(jacobian_a[k], jacobian_n[k], relative_precision * std::max(1.0, scale))
        << "output " << k / kIn << " input " << k % kIn;
  }
}

// |a - b| / max(|a|, |b|, floor).
inline double RelativeError(double a, double b, double floor = 1e-12) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), floor});
}

}  // namespace nerf

#endif  // NERF_CORE_TEST_HELPERS_H_
