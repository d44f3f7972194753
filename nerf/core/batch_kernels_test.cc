#include "nerf/core/batch_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "nerf/core/kernels.h"

namespace nerf {
namespace {

// Both kernels' values lie in [0, 1] and end up summed into pixels, so the error that matters is
// absolute: here in units of the float epsilon (the ulp of 1).
float EpsilonsApart(float a, float b) { return std::abs(a - b) / std::numeric_limits<float>::epsilon(); }

TEST(BatchKernels, AlphasAreTheScalarKernelsWithinAFewEpsilons) {
  // Densities from negative (relu: alpha 0) over the range training produces (up to exp(15)), with
  // deltas from a fine NDC lattice's to a coarse 360 one's, on odd counts (Eigen's tails).
  for (const size_t n : {1, 7, 16, 17, 1001}) {
    std::vector<float> raw(4 * n, -1.0f), delta(n), alpha(n);
    for (size_t i = 0; i < n; ++i) {
      raw[4 * i + 3] = i % 13 == 0 ? -2.0f : std::exp(-12.0f + 27.0f * i / n);
      delta[i] = std::exp(-9.0f + 9.0f * ((i * 7) % n) / n);
    }
    AlphasFromDensities(raw.data() + 3, 4, delta.data(), n, alpha.data());
    for (size_t i = 0; i < n; ++i) {
      float expected;
      AlphaFromDensity{delta[i]}(&raw[4 * i + 3], &expected);
      ASSERT_LE(EpsilonsApart(alpha[i], expected), 4) << "density " << raw[4 * i + 3] << " delta " << delta[i];
      ASSERT_GE(alpha[i], 0.0f);
      ASSERT_LE(alpha[i], 1.0f);
      if (raw[4 * i + 3] <= 0) {
        ASSERT_EQ(alpha[i], 0.0f);
      }
    }
  }
}

TEST(BatchKernels, SigmoidsAreTheScalarKernelWithinAFewEpsilonsAndStayFiniteOnHugeLogits) {
  std::vector<float> x;
  for (int i = -400; i <= 400; ++i) x.push_back(0.25f * i);
  for (float huge : {-1e30f, -200.0f, 200.0f, 1e30f}) x.push_back(huge);
  std::vector<float> y(x.size());
  Sigmoids(x.data(), x.size(), y.data());
  for (size_t i = 0; i < x.size(); ++i) {
    float expected;
    Sigmoid()(&x[i], &expected);
    ASSERT_TRUE(std::isfinite(y[i])) << x[i];
    ASSERT_LE(EpsilonsApart(y[i], expected), 4) << x[i];
  }
  std::vector<float> in_place = x;
  Sigmoids(in_place.data(), in_place.size(), in_place.data());
  EXPECT_EQ(in_place, y);
}

// A value does not depend on where it sits in its batch (the tail is padded into a whole packet).
TEST(BatchKernels, ValuesDoNotDependOnTheirPlaceInTheBatch) {
  std::vector<float> x(101), delta(101, 0.01f);
  for (size_t i = 0; i < x.size(); ++i) x[i] = -120.0f + 2.5f * i;
  std::vector<float> all(x.size()), alpha_all(x.size());
  Sigmoids(x.data(), x.size(), all.data());
  AlphasFromDensities(x.data(), 1, delta.data(), x.size(), alpha_all.data());
  for (size_t first = 1; first < 20; ++first) {
    const size_t n = x.size() - first;
    std::vector<float> part(n), alpha_part(n);
    Sigmoids(x.data() + first, n, part.data());
    AlphasFromDensities(x.data() + first, 1, delta.data() + first, n, alpha_part.data());
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(part[i], all[first + i]) << "first " << first << " i " << i;
      ASSERT_EQ(alpha_part[i], alpha_all[first + i]) << "first " << first << " i " << i;
    }
  }
}

}  // namespace
}  // namespace nerf
