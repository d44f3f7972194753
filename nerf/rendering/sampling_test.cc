#include "nerf/rendering/sampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <cmath>

namespace nerf {
namespace {

TEST(StratifiedDepths, LinearInDepthOrDisparity) {
  RandomStream rng(1, 2);
  double z[5];
  StratifiedDepths(2.0, 6.0, 5, false, false, &rng, z);
  for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(z[k], 2.0 + k);
  StratifiedDepths(2.0, 6.0, 5, true, false, &rng, z);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(1.0 / z[k], 0.5 + k * (1.0 / 6 - 0.5) / 4, 1e-15);
}

TEST(StratifiedDepths, PerturbedSamplesStayInTheirStrata) {
  RandomStream rng(1, 2);
  double z[9];
  for (int trial = 0; trial < 100; ++trial) {
    StratifiedDepths(0.0, 8.0, 9, false, true, &rng, z);
    for (int k = 0; k < 9; ++k) {
      EXPECT_GE(z[k], std::max(0.0, k - 0.5));
      EXPECT_LE(z[k], std::min(8.0, k + 0.5));
    }
  }
}

TEST(SamplePdf, OneHotPdfPutsSamplesInThatBin) {
  const double bins[6] = {0, 1, 2, 3, 4, 5};
  const double weights[5] = {0, 0, 1, 0, 0};
  double samples[64];
  RandomStream rng(5, 6);
  SamplePdf(bins, weights, 5, 64, true, &rng, samples);
  // u = 0 and u = 1 map to the ends of the support (bins 0 and 5, the 1e-5 padding); every
  // other evenly spaced u falls in bin 2.
  for (int s = 1; s < 63; ++s) {
    EXPECT_GE(samples[s], 2.0);
    EXPECT_LE(samples[s], 3.0);
  }
  EXPECT_EQ(samples[0], 0.0);
  EXPECT_NEAR(samples[63], 5.0, 1e-9);
  // Random u: only the 1e-5 padding (4e-5 of the mass) lies outside bin 2.
  int outside = 0;
  for (int trial = 0; trial < 200; ++trial) {
    SamplePdf(bins, weights, 5, 64, false, &rng, samples);
    for (double s : samples) outside += (s < 2.0 || s > 3.0);
  }
  EXPECT_LE(outside, 5);  // expected 0.5 of 12800
}

TEST(SamplePdf, AllZeroWeightsSampleUniformly) {
  const double bins[5] = {1, 2, 3, 4, 5};
  const double weights[4] = {0, 0, 0, 0};
  double samples[9];
  RandomStream rng(5, 6);
  SamplePdf(bins, weights, 4, 9, true, &rng, samples);
  for (int s = 0; s < 9; ++s) EXPECT_NEAR(samples[s], 1.0 + 0.5 * s, 1e-12);
}

TEST(SamplePdf, FollowsThePdf) {
  const double bins[3] = {0, 1, 2};
  const double weights[2] = {3, 1};
  RandomStream rng(7, 8);
  std::vector<double> samples(20000);
  SamplePdf(bins, weights, 2, samples.size(), false, &rng, samples.data());
  int first = 0;
  for (double s : samples) first += s < 1.0;
  EXPECT_NEAR(first / 20000.0, 0.75, 0.01);
}

// Random u on degenerate weights: all zero gives samples spread evenly over the bins; NaN, infinite
// and negative weights count as zero, so samples stay finite and inside the bins.
TEST(SamplePdf, RandomSamplesOnZeroAndNonFiniteWeights) {
  const int n_bins = 8;
  std::vector<double> bins(n_bins + 1);
  for (int b = 0; b <= n_bins; ++b) bins[b] = 2.0 + 0.5 * b;
  const std::vector<double> zero(n_bins, 0.0);
  std::vector<double> bad(n_bins, 0.0);
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  bad[5] = std::numeric_limits<double>::infinity();
  bad[6] = -3.0;
  for (const std::vector<double>* weights : {&zero, static_cast<const std::vector<double>*>(&bad)}) {
    RandomStream rng(7, 1);
    std::vector<double> samples(4000);
    SamplePdf(bins.data(), weights->data(), n_bins, samples.size(), /*det=*/false, &rng, samples.data());
    double mean = 0;
    for (double v : samples) {
      ASSERT_TRUE(std::isfinite(v));
      EXPECT_GE(v, bins.front());
      EXPECT_LE(v, bins.back());
      mean += v / samples.size();
    }
    EXPECT_NEAR(mean, 0.5 * (bins.front() + bins.back()), 0.05);  // uniform over [2, 6]
  }
}

}  // namespace
}  // namespace nerf
