#include "nerf/rendering/distortion_loss.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "nerf/core/test_helpers.h"
#include "nerf/rendering/volume_rendering.h"

namespace nerf {
namespace {

// The quadratic-time definition, for reference.
double DistortionByDefinition(const std::vector<double>& w, const std::vector<double>& s,
                              const std::vector<double>& delta) {
  double loss = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    for (size_t j = 0; j < w.size(); ++j) loss += w[i] * w[j] * std::abs(s[i] - s[j]);
    loss += w[i] * w[i] * delta[i] / 3;
  }
  return loss;
}

TEST(DistortionLoss, KnownAnswers) {
  // All the weight in one interval of width 0.02: 1/3 of the width.
  const double one_w[1] = {1.0}, one_s[1] = {0.4}, one_delta[1] = {0.02};
  EXPECT_NEAR(DistortionLoss(one_w, one_s, one_delta, 1), 0.02 / 3, 1e-15);
  // Half the weight at each end of the unit interval (points): 2 * 0.5 * 0.5 * 1.
  const double two_w[2] = {0.5, 0.5}, two_s[2] = {0.0, 1.0}, two_delta[2] = {0.0, 0.0};
  EXPECT_NEAR(DistortionLoss(two_w, two_s, two_delta, 2), 0.5, 1e-15);
  // Moving the same weights closer together lowers the loss in proportion.
  const double near_s[2] = {0.45, 0.55};
  EXPECT_NEAR(DistortionLoss(two_w, near_s, two_delta, 2), 0.05, 1e-15);
  // An empty ray costs nothing.
  const double zero_w[2] = {0.0, 0.0};
  EXPECT_EQ(DistortionLoss(zero_w, two_s, two_delta, 2), 0.0);
}

TEST(DistortionLoss, LinearTimeSumsEqualTheDefinitionAndGradientsMatchJets) {
  constexpr int n = 12;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> w(n), s(n), delta(n);
    double position = 0;
    for (int i = 0; i < n; ++i) {
      w[i] = uniform(rng) * (trial == 4 && i % 3 ? 0.0 : 1.0) / n;  // trial 4: sparse weights
      delta[i] = 0.01 + 0.05 * uniform(rng);
      s[i] = position + delta[i] / 2;
      position += delta[i] + (trial % 2 ? 0.1 * uniform(rng) : 0.0);  // odd trials: gaps between intervals
    }
    std::vector<double> d_w(n);
    const double loss = DistortionLossWithGradient(w.data(), s.data(), delta.data(), n, d_w.data());
    const double reference = DistortionByDefinition(w, s, delta);
    EXPECT_LT(RelativeError(loss, reference), 1e-13);
    EXPECT_LT(RelativeError(DistortionLoss(w.data(), s.data(), delta.data(), n), reference), 1e-13);

    using Jet = ceres::Jet<double, n>;
    std::vector<Jet> jet_w(n);
    for (int i = 0; i < n; ++i) jet_w[i] = Jet(w[i], i);
    const Jet jet_loss = DistortionLoss(jet_w.data(), s.data(), delta.data(), n);
    for (int k = 0; k < n; ++k) {
      EXPECT_LT(RelativeError(d_w[k], jet_loss.v[k], 1e-12), 1e-12) << "w " << k;
      const double h = 1e-6;
      std::vector<double> plus = w, minus = w;
      plus[k] += h;
      minus[k] -= h;
      const double numeric = (DistortionByDefinition(plus, s, delta) - DistortionByDefinition(minus, s, delta)) / (2 * h);
      EXPECT_LT(RelativeError(d_w[k], numeric, 1e-8), 1e-6) << "w " << k;
    }
  }
}

// The regulariser's gradient reaches the densities through the compositing backward: colour loss
// plus lambda * distortion of the compositing weights, against Jets through the whole forward.
TEST(DistortionLoss, ReachesTheDensitiesThroughCompositing) {
  constexpr int n = 7;
  const double lambda = 0.3;
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  std::vector<double> raw(4 * n), z(n), s(n), delta(n, 0.05);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 4; ++c) raw[4 * i + c] = normal(rng);
    raw[4 * i + 3] = std::abs(raw[4 * i + 3]) * 2 + 0.1;
    z[i] = 2.0 + 0.3 * i;
    s[i] = 0.05 * i + 0.025;
  }
  const std::vector<double> deltas(n, 0.3);
  const double g[3] = {0.7, -0.4, 1.3};
  const float background[3] = {0.2f, 0.9f, 0.5f};
  CompositeContext<double> ctx;
  RayRenderOutput<double> out;
  CompositeRayWithDeltas(raw.data(), z.data(), deltas.data(), n, static_cast<const double*>(nullptr), background,
                         &ctx, &out);
  std::vector<double> d_w(n), d_raw(4 * n);
  DistortionLossWithGradient(ctx.weight.data(), s.data(), delta.data(), n, d_w.data());
  for (double& v : d_w) v *= lambda;
  CompositeRayBackward(raw.data(), static_cast<const double*>(nullptr), n, background, ctx, g, d_w.data(),
                       d_raw.data());

  using Jet = ceres::Jet<double, 4 * n>;
  std::vector<Jet> jet_raw(4 * n), jet_z(n);
  for (int k = 0; k < 4 * n; ++k) jet_raw[k] = Jet(raw[k], k);
  for (int i = 0; i < n; ++i) jet_z[i] = Jet(z[i]);
  CompositeContext<Jet> jet_ctx;
  RayRenderOutput<Jet> jet_out;
  CompositeRayWithDeltas(jet_raw.data(), jet_z.data(), deltas.data(), n, static_cast<const Jet*>(nullptr),
                         background, &jet_ctx, &jet_out);
  const Jet loss = jet_out.rgb[0] * g[0] + jet_out.rgb[1] * g[1] + jet_out.rgb[2] * g[2] +
                   lambda * DistortionLoss(jet_ctx.weight.data(), s.data(), delta.data(), n);
  double density_gradient = 0;
  for (int k = 0; k < 4 * n; ++k) {
    EXPECT_LT(RelativeError(d_raw[k], loss.v[k], 1e-12), 1e-9) << "raw " << k;
    if (k % 4 == 3) density_gradient += std::abs(d_raw[k]);
  }
  EXPECT_GT(density_gradient, 0);
}

}  // namespace
}  // namespace nerf
