#include "pipeline/image_metrics.h"

#include <gtest/gtest.h>

#include <random>

namespace nerf {
namespace {

TEST(Ssim, OneForIdenticalImagesAndLowerForNoise) {
  Image a(64, 48, 3);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> uniform(0, 1);
  for (float& p : a.pixels) p = uniform(rng);
  EXPECT_NEAR(Ssim(a, a), 1.0, 1e-12);
  Image b = a;
  std::normal_distribution<float> noise(0, 0.1f);
  for (float& p : b.pixels) p += noise(rng);
  const double noisy = Ssim(a, b);
  EXPECT_LT(noisy, 0.95);
  EXPECT_GT(noisy, 0.3);
  // A constant offset keeps structure but lowers luminance similarity a little.
  Image c = a;
  for (float& p : c.pixels) p = std::min(1.0f, p + 0.02f);
  EXPECT_GT(Ssim(a, c), noisy);
}

}  // namespace
}  // namespace nerf
