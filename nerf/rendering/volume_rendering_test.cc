#include "nerf/rendering/volume_rendering.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

TEST(VolumeRendering, ConstantDensityTransmitsExpMinusSigmaD) {
  // n samples spread evenly over [0, d]; the last sample is empty so that the ray leaves the medium
  // with transmittance prod(1 - alpha_i + 1e-10) = exp(-sigma d) up to the 1e-10 terms (n * 1e-10
  // relative at most).
  const int n = 65;
  const double sigma = 1.7, d = 2.0;
  std::vector<double> raw(4 * n, 0.0), z(n);
  for (int i = 0; i < n; ++i) {
    z[i] = d * i / (n - 1);
    raw[4 * i + 3] = i + 1 < n ? sigma : -1.0;
  }
  CompositeContext<double> ctx;
  RayRenderOutput<double> out;
  CompositeRay(raw.data(), z.data(), n, 1.0, static_cast<const double*>(nullptr), false, &ctx, &out);
  EXPECT_LT(RelativeError(ctx.transmittance[n - 1], std::exp(-sigma * d)), 1e-8);
  // acc = sum T_i alpha_i telescopes to 1 - T_n plus 1e-10 * T_i per sample: 2n * 1e-10 absolute.
  EXPECT_NEAR(1.0 - out.acc, std::exp(-sigma * d), 2 * n * 1e-10);
  // |d| scales distances: the same medium seen along a direction of norm 2 is twice as thick.
  CompositeRay(raw.data(), z.data(), n, 2.0, static_cast<const double*>(nullptr), false, &ctx, &out);
  EXPECT_NEAR(1.0 - out.acc, std::exp(-2 * sigma * d), 2 * n * 1e-10);
  EXPECT_LT(RelativeError(ctx.transmittance[n - 1], std::exp(-2 * sigma * d)), 1e-8);
}

TEST(VolumeRendering, OneOpaqueSampleReturnsItsColour) {
  const double logits[3] = {0.3, -1.2, 2.0};
  std::vector<double> raw(4 * 4, 0.0), z = {1.0, 1.5, 2.0, 2.5};
  for (int c = 0; c < 3; ++c) raw[4 * 1 + c] = logits[c];
  raw[4 * 1 + 3] = 1e8;  // sample 1 opaque, the others empty
  for (int i : {0, 2, 3}) raw[4 * i + 3] = -5.0;
  CompositeContext<double> ctx;
  RayRenderOutput<double> out;
  for (bool white : {false, true}) {
    CompositeRay(raw.data(), z.data(), 4, 1.0, static_cast<const double*>(nullptr), white, &ctx, &out);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[c], 1.0 / (1.0 + std::exp(-logits[c])), 1e-9);
    EXPECT_NEAR(out.acc, 1.0, 1e-9);
    EXPECT_NEAR(out.depth, 1.5, 1e-9);
    EXPECT_NEAR(out.disp, 1.0 / 1.5, 1e-9);
  }
}

TEST(VolumeRendering, EmptyRayShowsTheBackground) {
  std::vector<double> raw(4 * 3, 0.0), z = {1, 2, 3};
  for (int i = 0; i < 3; ++i) raw[4 * i + 3] = -1.0;
  CompositeContext<double> ctx;
  RayRenderOutput<double> out;
  CompositeRay(raw.data(), z.data(), 3, 1.0, static_cast<const double*>(nullptr), true, &ctx, &out);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(out.rgb[c], 1.0);
  EXPECT_EQ(out.acc, 0.0);
  EXPECT_EQ(out.disp, 0.0);  // nothing on the ray: infinitely far, not NaN
}

TEST(VolumeRendering, AccumulatedOpacityStaysInUnitInterval) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> log_sigma(-10, 10), logit(-50, 50);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + trial % 40;
    std::vector<float> raw(4 * n), z(n);
    double depth = 0.5;
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) raw[4 * i + c] = logit(rng);
      raw[4 * i + 3] = (trial % 3 == 0 ? -1 : 1) * std::pow(10.0, log_sigma(rng));
      depth += std::pow(10.0, log_sigma(rng) / 2);
      z[i] = depth;
    }
    CompositeContext<float> ctx;
    RayRenderOutput<float> out;
    CompositeRay(raw.data(), z.data(), n, 1.0, static_cast<const float*>(nullptr), trial % 2 == 0, &ctx, &out);
    EXPECT_GE(out.acc, 0.0f);
    EXPECT_LE(out.acc, 1.0f + 1e-6f);
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(out.rgb[c]));
    EXPECT_TRUE(std::isfinite(out.disp));
  }
}

// d(sum_c g_c rgb_c)/d raw: the reverse walk against Jets over all 4n raw values and against
// central differences.
TEST(VolumeRendering, BackwardMatchesJetsAndFiniteDifferences) {
  constexpr int n = 6;
  std::mt19937 rng(9);
  std::normal_distribution<double> normal;
  std::vector<double> raw(4 * n), z(n), noise(n);
  double depth = 1.0;
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 4; ++c) raw[4 * i + c] = normal(rng);
    raw[4 * i + 3] = std::abs(raw[4 * i + 3]) * 3 + 0.1;
    z[i] = depth += 0.3 + 0.1 * std::abs(normal(rng));
    noise[i] = 0.1 * normal(rng);
  }
  const double g[3] = {0.7, -0.4, 1.3};
  const float grey_green[3] = {0.2f, 0.9f, 0.5f};  // random-background training composites on such colours
  for (const float* background : {WhiteOrNone(false), WhiteOrNone(true), grey_green}) {
    CompositeContext<double> ctx;
    RayRenderOutput<double> out;
    CompositeRay(raw.data(), z.data(), n, 1.3, noise.data(), background, &ctx, &out);
    std::vector<double> d_raw(4 * n);
    CompositeRayBackward(raw.data(), noise.data(), n, background, ctx, g, d_raw.data());

    using Jet = ceres::Jet<double, 4 * n>;
    std::vector<Jet> jet_raw(4 * n), jet_z(n), jet_noise(n);
    for (int k = 0; k < 4 * n; ++k) jet_raw[k] = Jet(raw[k], k);
    for (int i = 0; i < n; ++i) {
      jet_z[i] = Jet(z[i]);
      jet_noise[i] = Jet(noise[i]);
    }
    CompositeContext<Jet> jet_ctx;
    RayRenderOutput<Jet> jet_out;
    CompositeRay(jet_raw.data(), jet_z.data(), n, 1.3, jet_noise.data(), background, &jet_ctx, &jet_out);
    const Jet loss = jet_out.rgb[0] * g[0] + jet_out.rgb[1] * g[1] + jet_out.rgb[2] * g[2];
    for (int k = 0; k < 4 * n; ++k) {
      EXPECT_LT(RelativeError(d_raw[k], loss.v[k], 1e-12), 1e-9) << "raw " << k;
      auto loss_at = [&](double value) {
        std::vector<double> r = raw;
        r[k] = value;
        CompositeContext<double> c;
        RayRenderOutput<double> o;
        CompositeRay(r.data(), z.data(), n, 1.3, noise.data(), background, &c, &o);
        return o.rgb[0] * g[0] + o.rgb[1] * g[1] + o.rgb[2] * g[2];
      };
      const double h = 1e-6;
      const double numeric = (loss_at(raw[k] + h) - loss_at(raw[k] - h)) / (2 * h);
      EXPECT_LT(RelativeError(d_raw[k], numeric, 1e-6), 1e-5) << "raw " << k;
    }
  }
}

// Stiff rays in float and double: sigma in {0, 1e-8, 1e4, 1e8}, spacings 1e-10 and 1e10, huge
// logits. Values and gradients stay finite, and float agrees with double.
template <typename T>
void RenderStiffRay(double sigma, double spacing, double logit, RayRenderOutput<T>* out,
                    std::vector<T>* d_raw) {
  const int n = 4;
  std::vector<T> raw(4 * n), z(n);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) raw[4 * i + c] = T(c == 1 ? -logit : logit);
    raw[4 * i + 3] = T(sigma);
    z[i] = T(i * spacing);  // from 0: 1 + 1e-10 is not representable in float
  }
  CompositeContext<T> ctx;
  CompositeRay(raw.data(), z.data(), n, 1.0, static_cast<const T*>(nullptr), true, &ctx, out);
  const T g[3] = {T(1), T(-1), T(0.5)};
  d_raw->resize(4 * n);
  CompositeRayBackward(raw.data(), static_cast<const T*>(nullptr), n, true, ctx, g, d_raw->data());
}

TEST(VolumeRenderingStability, StiffRaysStayFiniteAndFloatTracksDouble) {
  for (double sigma : {0.0, 1e-8, 1e4, 1e8}) {
    for (double spacing : {1e-10, 1e10}) {
      for (double logit : {0.5, 1e4}) {
        SCOPED_TRACE(testing::Message() << "sigma " << sigma << " spacing " << spacing << " logit " << logit);
        RayRenderOutput<double> out_d;
        RayRenderOutput<float> out_f;
        std::vector<double> d_d;
        std::vector<float> d_f;
        RenderStiffRay(sigma, spacing, logit, &out_d, &d_d);
        RenderStiffRay(sigma, spacing, logit, &out_f, &d_f);
        for (int c = 0; c < 3; ++c) {
          ASSERT_TRUE(std::isfinite(out_f.rgb[c]) && std::isfinite(out_d.rgb[c]));
          // Colours are sums of <= 4 products in [0, 1]: a few float ulps of 1.
          EXPECT_NEAR(out_f.rgb[c], out_d.rgb[c], 1e-6);
        }
        EXPECT_NEAR(out_f.acc, out_d.acc, 1e-6);
        for (size_t k = 0; k < d_f.size(); ++k) {
          ASSERT_TRUE(std::isfinite(d_f[k]) && std::isfinite(d_d[k])) << k;
          // Density gradients scale with delta (up to 1e10): compare relative to the largest.
          double scale = 1e-30;
          for (double v : d_d) scale = std::max(scale, std::abs(v));
          EXPECT_LE(std::abs(d_f[k] - d_d[k]), 1e-5 * scale + 1e-6) << k;
        }
      }
    }
  }
}

}  // namespace
}  // namespace nerf
