#include "pipeline/image_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

// SSIM over windows cut with a margin of SSIM's window radius: each window's interior has exactly the
// values of the full image's SSIM map there, so the mean over windows that tile the interior is the
// full image's SSIM over that interior.
TEST(Ssim, InteriorOfWindowsIsTheFullImagesMap) {
  const int width = 96, height = 64, margin = 5, tile = 16;
  Image a(width, height, 3), b(width, height, 3);
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::normal_distribution<float> noise(0, 0.08f);
  for (size_t k = 0; k < a.pixels.size(); ++k) {
    a.pixels[k] = 0.5f + 0.4f * std::sin(0.05f * k) * uniform(rng);
    b.pixels[k] = std::clamp(a.pixels[k] + noise(rng), 0.0f, 1.0f);
  }
  auto crop = [&](const Image& image, int x0, int y0, int w, int h) {
    Image out(w, h, 3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) out.at(x, y, c) = image.at(x0 + x, y0 + y, c);
    return out;
  };
  // The full interior [margin, size - margin) as one window, and tiled into 16x16 windows.
  const double interior = SsimInterior(a, b, margin);
  double tiled = 0;
  int n = 0;
  for (int y0 = margin; y0 + tile <= height - margin; y0 += tile) {
    for (int x0 = margin; x0 + tile <= width - margin; x0 += tile) {
      const int w = tile + 2 * margin;
      tiled += SsimInterior(crop(a, x0 - margin, y0 - margin, w, w), crop(b, x0 - margin, y0 - margin, w, w), margin);
      ++n;
    }
  }
  ASSERT_EQ(n, 5 * 3);
  // A cell at the image's corner, its window cut by the border there: the window reflects at the
  // border as the full image does, so the values match the full map's.
  for (const auto& [x0, y0] : std::vector<std::pair<int, int>>{{0, 0}, {80, 48}, {0, 30}}) {
    const int wx0 = std::max(0, x0 - margin), wy0 = std::max(0, y0 - margin);
    const int wx1 = std::min(width, x0 + tile + margin), wy1 = std::min(height, y0 + tile + margin);
    const double in_window = SsimOver(crop(a, wx0, wy0, wx1 - wx0, wy1 - wy0), crop(b, wx0, wy0, wx1 - wx0, wy1 - wy0),
                                      x0 - wx0, y0 - wy0, tile, tile);
    EXPECT_NEAR(in_window, SsimOver(a, b, x0, y0, tile, tile), 1e-9) << x0 << "," << y0;
  }
  // The tiles cover [5, 85) x [5, 53) of the interior [5, 91) x [5, 59); compare on that region.
  const double covered = SsimInterior(crop(a, 0, 0, 90, 58), crop(b, 0, 0, 90, 58), margin);
  EXPECT_NEAR(tiled / n, covered, 1e-9);
  EXPECT_NEAR(interior, Ssim(a, b), 0.05);  // the border band differs a little (reflected windows)
}

}  // namespace
}  // namespace nerf
