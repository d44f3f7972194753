#include "nerf/core/kernels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "nerf/core/jet_eval.h"
#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

TEST(Kernels, ValuesAreTheTextbookOnes) {
  double y;
  const double x = 0.3;
  Sigmoid()(&x, &y);
  EXPECT_DOUBLE_EQ(y, 1.0 / (1.0 + std::exp(-0.3)));
  const double sigma = 2.0;
  AlphaFromDensity{0.25}(&sigma, &y);
  EXPECT_DOUBLE_EQ(y, 1.0 - std::exp(-0.5));
  const double negative = -3.0;
  AlphaFromDensity{0.25}(&negative, &y);
  EXPECT_EQ(y, 0.0);  // relu
  const double in[2] = {0.8, 0.25};
  double out[2];
  CompositeStep()(in, out);
  EXPECT_DOUBLE_EQ(out[0], 0.2);
  EXPECT_DOUBLE_EQ(out[1], 0.8 * (0.75 + 1e-10));
}

TEST(Kernels, JetDerivativesMatchNumericDifferences) {
  ExpectJetMatchesNumericDiff<1, 1>(Sigmoid(), {0.7});
  ExpectJetMatchesNumericDiff<1, 1>(Sigmoid(), {-2.5});
  ExpectJetMatchesNumericDiff<1, 1>(AlphaFromDensity{0.03}, {4.0});
  ExpectJetMatchesNumericDiff<1, 1>(Relu(), {1.5});
  ExpectJetMatchesNumericDiff<2, 2>(CompositeStep(), {0.6, 0.3});
  ExpectJetMatchesNumericDiff<1, 1>(SquaredError{0.25}, {0.9});
  ExpectJetMatchesNumericDiff<6, 6>(NdcRay{504, 378, 407.5, 407.5, 1.0},
                                    {0.1, -0.2, 0.3, 0.2, 0.1, -1.0});
}

TEST(Kernels, NdcMapsNearPlaneToMinusOneAndInfinityToPlusOne) {
  const NdcRay ndc{640, 480, 500, 500, 1.0};
  const double in[6] = {0.3, -0.1, 0.5, 0.1, 0.05, -1.0};
  double out[6];
  ndc(in, out);
  EXPECT_NEAR(out[2], -1.0, 1e-15);  // the origin is moved onto the near plane z = -near
  EXPECT_NEAR(out[2] + out[5], 1.0, 1e-15);  // t = 1 in NDC is infinitely far
  // A point at depth z along the ray lands at NDC z = 1 + 2 near / z.
  const double t = -(1.0 + in[2]) / in[5];
  const double s = 3.0;  // world ray parameter beyond the near plane
  const double point_z = in[2] + (t + s) * in[5];
  const double ndc_t = 1.0 - (in[2] + t * in[5]) / point_z;  // NDC parameter of that point
  EXPECT_NEAR(out[2] + ndc_t * out[5], 1.0 + 2.0 / point_z, 1e-12);
}

// --- Stiff and extreme inputs -------------------------------------------------------------

TEST(KernelsStability, SigmoidOfHugeLogits) {
  // The textbook form's Jet derivative is NaN here; the kernel's is finite and (nearly) 0.
  using Jet = ceres::Jet<double, 1>;
  const Jet x(-1e4, 0);
  const Jet naive = Jet(1.0) / (Jet(1.0) + exp(-x));
  EXPECT_TRUE(std::isnan(naive.v[0]));
  for (double logit : {-1e4, -100.0, -20.0, 0.0, 20.0, 100.0, 1e4}) {
    double value_d;
    const double dd = Derivative1(Sigmoid(), logit, &value_d);
    float value_f;
    const float df = Derivative1(Sigmoid(), static_cast<float>(logit), &value_f);
    EXPECT_TRUE(std::isfinite(value_d) && std::isfinite(dd)) << logit;
    EXPECT_TRUE(std::isfinite(value_f) && std::isfinite(df)) << logit;
    EXPECT_GE(value_f, 0.0f);
    EXPECT_LE(value_f, 1.0f);
    // float carries 24 bits: values in [0, 1] agree to a few ulps of 1 (1.2e-7 each).
    EXPECT_NEAR(value_f, value_d, 3e-7) << logit;
    EXPECT_NEAR(df, dd, 3e-7) << logit;
  }
}

TEST(KernelsStability, AlphaOfTinyDensity) {
  // sigma * delta = 1e-18: 1 - exp(-x) rounds to 0 in float, -expm1(-x) keeps full precision.
  const float sigma = 1e-8f, delta = 1e-10f;
  EXPECT_EQ(1.0f - std::exp(-sigma * delta), 0.0f);
  float alpha;
  AlphaFromDensity{delta}(&sigma, &alpha);
  EXPECT_LT(RelativeError(alpha, 1e-18), 1e-6);
}

TEST(KernelsStability, AlphaOverExtremeDensitiesAndSpacings) {
  for (double sigma : {0.0, 1e-8, 1e4, 1e8}) {
    for (double delta : {1e-10, 1e10}) {
      double alpha_d;
      const double d_d = Derivative1(AlphaFromDensity{delta}, sigma, &alpha_d);
      float alpha_f;
      const float d_f = Derivative1(AlphaFromDensity{delta}, static_cast<float>(sigma), &alpha_f);
      SCOPED_TRACE(testing::Message() << "sigma " << sigma << " delta " << delta);
      ASSERT_TRUE(std::isfinite(alpha_f) && std::isfinite(d_f));
      ASSERT_TRUE(std::isfinite(alpha_d) && std::isfinite(d_d));
      EXPECT_GE(alpha_f, 0.0f);
      EXPECT_LE(alpha_f, 1.0f);
      // One rounding of sigma * delta and one of expm1: a few float ulps, relative.
      EXPECT_LT(RelativeError(alpha_f, alpha_d, 1e-30), 1e-6);
      // The derivative exp(-x) * delta spans 1e-10..1e10: compare relatively, or as 0 when it
      // underflows in both.
      EXPECT_LT(RelativeError(d_f, d_d, 1e-30), 1e-5);
    }
  }
}

// Rays almost parallel to the image plane, and rays pointing backwards (d_z > 0), stay finite with
// finite derivatives; away from the clamp |d_z| >= 1e-6 the Jet derivatives are the numeric ones.
TEST(KernelsStability, NdcOfGrazingRays) {
  const NdcRay ndc{504, 378, 407.5, 407.5, 1.0};
  for (double dz : {-1e-3, -1e-9, -1e-14, 0.0, 1e-14, 1e-9, 1e-3, 0.5}) {
    for (bool use_float : {false, true}) {
      const double in[6] = {0.1, -0.2, 0.05, 1.0, 0.5, dz};
      double out[6], jacobian[36];
      if (use_float) {
        float in_f[6], out_f[6], jac_f[36];
        for (int k = 0; k < 6; ++k) in_f[k] = in[k];
        EvaluateWithJacobian<6, 6>(ndc, in_f, out_f, jac_f);
        for (int k = 0; k < 6; ++k) out[k] = out_f[k];
        for (int k = 0; k < 36; ++k) jacobian[k] = jac_f[k];
      } else {
        EvaluateWithJacobian<6, 6>(ndc, in, out, jacobian);
      }
      for (double v : out) EXPECT_TRUE(std::isfinite(v)) << "dz " << dz << " float " << use_float;
      for (double v : jacobian) EXPECT_TRUE(std::isfinite(v)) << "dz " << dz << " float " << use_float;
    }
  }
  // Where no clamp applies, the derivative is the true one.
  // Nearly grazing rays (d_z = -0.05 and -1e-3: derivatives up to 1e6, a 1 / d_z^2 curve that
  // defeats Ridders' wide first steps): central differences with a step far below |d_z|.
  for (double dz : {-0.05, -1e-3}) {
    const double x[6] = {0.1, -0.2, 0.05, 1.0, 0.5, dz};
    double out[6], jacobian[36];
    EvaluateWithJacobian<6, 6>(ndc, x, out, jacobian);
    for (int i = 0; i < 6; ++i) {
      const double h = i == 5 ? 1e-3 * std::abs(dz) : 1e-6;
      double plus[6], minus[6], out_plus[6], out_minus[6];
      std::copy(x, x + 6, plus);
      std::copy(x, x + 6, minus);
      plus[i] += h;
      minus[i] -= h;
      ndc(plus, out_plus);
      ndc(minus, out_minus);
      for (int o = 0; o < 6; ++o) {
        const double numeric = (out_plus[o] - out_minus[o]) / (2 * h);
        EXPECT_LT(RelativeError(jacobian[o * 6 + i], numeric, 1.0), 1e-5)
            << "d_z " << dz << " output " << o << " input " << i;
      }
    }
  }
  ExpectJetMatchesNumericDiff<6, 6>(ndc, {0.1, -0.2, 0.05, 0.3, 0.5, 0.4}, 1e-6);
  // Inside the clamp the direction's z is held at -1e-6: the output no longer depends on it.
  double jacobian[36], out[6];
  const double in[6] = {0.1, -0.2, 0.05, 1.0, 0.5, -1e-9};
  EvaluateWithJacobian<6, 6>(ndc, in, out, jacobian);
  for (int o = 0; o < 6; ++o) EXPECT_EQ(jacobian[o * 6 + 5], 0.0) << o;
}

// One compositing step at the extremes: exact values, and the Jet Jacobian equals the closed form
// [[alpha, T], [1 - alpha + 1e-10, -T]] of w = T alpha, T' = T (1 - alpha + 1e-10).
TEST(KernelsStability, CompositeStepOfOpaqueAndEmptySamples) {
  for (double transmittance : {1.0, 1e-30, 0.0}) {
    for (double alpha : {0.0, 1e-18, 1.0}) {
      const double in[2] = {transmittance, alpha};
      double out[2], jacobian[4];
      EvaluateWithJacobian<2, 2>(CompositeStep(), in, out, jacobian);
      EXPECT_EQ(out[0], transmittance * alpha);
      EXPECT_EQ(out[1], transmittance * (1 - alpha + 1e-10));
      EXPECT_GE(out[1], 0.0);
      EXPECT_EQ(jacobian[0], alpha);
      EXPECT_EQ(jacobian[1], transmittance);
      EXPECT_EQ(jacobian[2], 1 - alpha + 1e-10);
      EXPECT_EQ(jacobian[3], -transmittance);
      // An opaque sample passes on only the 1e-10 floor, never a negative transmittance.
      if (alpha == 1.0) EXPECT_NEAR(out[1], transmittance * 1e-10, 1e-25);
    }
  }
}

}  // namespace
}  // namespace nerf
