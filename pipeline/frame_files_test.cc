#include "pipeline/frame_files.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

Image Gradient(int width, int height, float offset) {
  Image image(width, height, 3);
  for (size_t k = 0; k < image.pixels.size(); ++k)
    image.pixels[k] = offset + static_cast<float>(k % 997) / 900.0f - 0.05f;
  return image;
}

// A frame's colours rounded once, written and read back, are the same 8-bit levels; its disparity
// comes back as the same floats.
TEST(FrameFiles, FramesComeBackAsWritten) {
  const fs::path dir = MakeTestTempDir();
  const Image rgb = QuantizedRgb(Gradient(17, 9, 0.0f));
  for (float v : rgb.pixels) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
    EXPECT_EQ(std::floor(v * 255.0f + 0.5f) / 255.0f, v);  // already on a level
  }
  std::vector<float> disparity(17 * 9);
  for (size_t p = 0; p < disparity.size(); ++p) disparity[p] = 0.1f + 1e-3f * p + 1e-9f * (p % 7);
  WriteFrameFiles(dir.string(), 0, rgb, disparity);
  WriteFrameFiles(dir.string(), 1, rgb, disparity);
  EXPECT_TRUE(fs::exists(dir / "rgb_00000.png"));
  EXPECT_TRUE(fs::exists(dir / "disparity_00001.tif"));
  EXPECT_EQ(CountFrameFiles(dir.string()), 2);
  const Image back = ReadRgbFrame(dir.string(), 1);
  ASSERT_EQ(back.pixels.size(), rgb.pixels.size());
  for (size_t k = 0; k < rgb.pixels.size(); ++k) {
    ASSERT_EQ(std::lround(back.pixels[k] * 255), std::lround(rgb.pixels[k] * 255)) << k;
  }
  EXPECT_EQ(ReadDisparityFrame(dir.string(), 1, 17, 9), disparity);
}

// A folder with a gap, or a colour frame without its disparity, is refused naming the frame.
TEST(FrameFiles, AGapIsRefusedNamingTheMissingFrame) {
  const fs::path dir = MakeTestTempDir();
  const Image rgb = QuantizedRgb(Gradient(4, 4, 0.2f));
  const std::vector<float> disparity(16, 0.5f);
  for (int i : {0, 1, 3}) WriteFrameFiles(dir.string(), i, rgb, disparity);
  try {
    CountFrameFiles(dir.string());
    ADD_FAILURE() << "a gap was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.string() + ": frame 2 is missing (rgb_00002.png)"), std::string::npos)
        << e.what();
  }
  WriteFrameFiles(dir.string(), 2, rgb, disparity);
  EXPECT_EQ(CountFrameFiles(dir.string()), 4);
  fs::remove(dir / "disparity_00001.tif");
  EXPECT_THROW(CountFrameFiles(dir.string()), InputError);
  EXPECT_THROW(CountFrameFiles((dir / "nothing").string()), InputError);
}

}  // namespace
}  // namespace nerf
