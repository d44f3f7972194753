#include "datasets/image.h"
#include "datasets/cmyk_jpeg_test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {

TEST(Image, RgbaPngRoundTripsStraightAlphaTo8Bits) {
  Image image(4, 3, 4);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 4; ++x) {
      image.at(x, y, 0) = x / 3.0f;
      image.at(x, y, 1) = y / 2.0f;
      image.at(x, y, 2) = 0.25f;
      image.at(x, y, 3) = (x + y) / 5.0f;
    }
  }
  const std::string path = (MakeTestTempDir() / "rgba.png").string();
  WriteImage(path, image);
  const Image back = ReadImage(path);
  ASSERT_EQ(back.channels, 4);
  ASSERT_EQ(back.width, 4);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 4; ++x) {
      EXPECT_NEAR(back.at(x, y, 3), image.at(x, y, 3), 0.5 / 255);
      if (image.at(x, y, 3) > 0.3f) {  // colour of nearly transparent pixels is quantised harder
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(back.at(x, y, c), image.at(x, y, c), 2.0 / 255);
      }
    }
  }
}

TEST(Image, Reads16BitPng) {
  const std::string path = (MakeTestTempDir() / "deep.png").string();
  OIIO::ImageSpec spec(2, 1, 3, OIIO::TypeDesc::UINT16);
  const uint16_t pixels[6] = {0, 32768, 65535, 1000, 2000, 3000};
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out->open(path, spec) && out->write_image(OIIO::TypeDesc::UINT16, pixels) && out->close());
  const Image image = ReadImage(path);
  EXPECT_NEAR(image.at(0, 0, 1), 32768.0 / 65535.0, 1e-6);
  EXPECT_NEAR(image.at(1, 0, 0), 1000.0 / 65535.0, 1e-6);
}

TEST(Image, AppliesExifOrientation) {
  // 3 wide, 2 high, stored with Orientation 6 (rotate 90 degrees clockwise to display).
  const std::string path = (MakeTestTempDir() / "rotated.jpg").string();
  OIIO::ImageSpec spec(3, 2, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Orientation", 6);
  std::vector<uint8_t> pixels(18, 128);
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out->open(path, spec) && out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) &&
              out->close());
  const Image image = ReadImage(path);
  EXPECT_EQ(image.width, 2);
  EXPECT_EQ(image.height, 3);
  const ImageSize size = ReadImageSize(path);
  EXPECT_EQ(size.width, 2);
  EXPECT_EQ(size.height, 3);
}

TEST(Image, ResizeKeepsExifFocalLength) {
  const std::string dir = MakeTestTempDir().string();
  OIIO::ImageSpec spec(16, 12, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Exif:FocalLength", 4.25f);
  std::vector<uint8_t> pixels(16 * 12 * 3, 200);
  auto out = OIIO::ImageOutput::create(dir + "/in.jpg");
  ASSERT_TRUE(out->open(dir + "/in.jpg", spec) && out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) &&
              out->close());
  ResizeImageFile(dir + "/in.jpg", dir + "/out.jpg", 4, 3);
  auto in = OIIO::ImageInput::open(dir + "/out.jpg");
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().width, 4);
  EXPECT_NEAR(in->spec().get_float_attribute("Exif:FocalLength"), 4.25f, 1e-4);
  EXPECT_NEAR(ReadImage(dir + "/out.jpg").at(1, 1, 0), 200 / 255.0, 3 / 255.0);
}

TEST(Image, MissingAndCorruptFilesAreNamed) {
  EXPECT_INPUT_ERROR(ReadImage("/no/such.png"), "/no/such.png: image file not found");
  // A PNG cut short and a file that is no image at all.
  const std::filesystem::path dir = MakeTestTempDir();
  Image image(32, 32, 3);
  WriteImage((dir / "good.png").string(), image);
  const std::string bytes = ReadFileToString((dir / "good.png").string());
  std::ofstream((dir / "truncated.png").string(), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::ofstream((dir / "garbage.jpg").string(), std::ios::binary) << "this is not a JPEG";
  EXPECT_INPUT_ERROR(ReadImage((dir / "truncated.png").string()), "truncated.png: cannot");
  EXPECT_INPUT_ERROR(ReadImage((dir / "garbage.jpg").string()), "garbage.jpg: cannot read image");
  EXPECT_INPUT_ERROR(ReadImageSize((dir / "garbage.jpg").string()), "garbage.jpg: cannot read image");
  EXPECT_FALSE(HasImageExtension("notes.txt"));
  EXPECT_TRUE(HasImageExtension("IMG_1.JPG"));
}

}  // namespace
}  // namespace nerf

namespace nerf {
namespace {

// What phones and editors leave in a photo folder besides 8-bit RGB: greyscale, greyscale with
// alpha and 16-bit files are read as RGB with the same light.
TEST(Image, GreyscaleAndSixteenBitPhotosReadAsRgb) {
  const std::string dir = MakeTestTempDir().string();
  auto write = [&](const std::string& name, int channels, OIIO::TypeDesc type, const void* pixels) {
    OIIO::ImageSpec spec(2, 1, channels, type);
    if (channels == 2) spec.alpha_channel = 1;
    auto out = OIIO::ImageOutput::create(dir + "/" + name);
    ASSERT_TRUE(out && out->open(dir + "/" + name, spec) && out->write_image(type, pixels) && out->close());
  };
  const uint8_t grey[2] = {0, 255};
  write("grey.png", 1, OIIO::TypeDesc::UINT8, grey);
  const uint16_t grey16[2] = {65535, 32768};
  write("grey16.png", 1, OIIO::TypeDesc::UINT16, grey16);
  const uint8_t grey_alpha[4] = {51, 255, 204, 255};
  write("grey_alpha.png", 2, OIIO::TypeDesc::UINT8, grey_alpha);
  const Image a = ReadImage(dir + "/grey.png");
  ASSERT_EQ(a.channels, 3);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(a.at(0, 0, c), 0.0f);
    EXPECT_EQ(a.at(1, 0, c), 1.0f);
  }
  const Image b = ReadImage(dir + "/grey16.png");
  ASSERT_EQ(b.channels, 3);
  EXPECT_NEAR(b.at(1, 0, 2), 32768.0 / 65535.0, 1e-6);
  const Image c = ReadImage(dir + "/grey_alpha.png");
  ASSERT_EQ(c.channels, 3);
  EXPECT_NEAR(c.at(0, 0, 1), 0.2, 1e-6);
  EXPECT_NEAR(c.at(1, 0, 0), 0.8, 1e-6);
}

// A CMYK JPEG (a print-ready export) reads as RGB: no ink is white, full black ink is black, and
// cyan and yellow ink make green.
TEST(Image, CmykJpegReadsAsRgb) {
  const std::string path = (MakeTestTempDir() / "print.jpg").string();
  std::vector<unsigned char> inks;
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 24; ++x) {
      const std::vector<unsigned char> pixel = x < 8 ? std::vector<unsigned char>{255, 255, 255, 255}  // no ink
                                             : x < 16 ? std::vector<unsigned char>{255, 255, 255, 0}  // black
                                                      : std::vector<unsigned char>{0, 255, 0, 255};   // C + Y
      inks.insert(inks.end(), pixel.begin(), pixel.end());
    }
  }
  ASSERT_TRUE(WriteCmykJpeg(path, 24, 8, inks));
  const ImageSize size = ReadImageSize(path);
  EXPECT_EQ(size.channels, 3);
  const Image image = ReadImage(path);
  ASSERT_EQ(image.channels, 3);
  const float white[3] = {1, 1, 1}, black[3] = {0, 0, 0}, green[3] = {0, 1, 0};
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(image.at(3, 4, c), white[c], 0.02) << c;
    EXPECT_NEAR(image.at(11, 4, c), black[c], 0.02) << c;
    EXPECT_NEAR(image.at(20, 4, c), green[c], 0.02) << c;
  }
}

}  // namespace
}  // namespace nerf
