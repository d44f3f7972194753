// The pose pipeline end to end on a synthetic scene: textured planes rendered from known cameras,
// poses recovered by COLMAP, compared after a similarity alignment. Plus the failures it must name.
#include "sfm/pose_pipeline.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "datasets/camera_set_comparison.h"
#include "datasets/cmyk_jpeg_test_util.h"
#include "datasets/image.h"
#include "datasets/llff_loader.h"
#include "sfm/synthetic_scene_test_util.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

std::vector<Eigen::Matrix4d> SyntheticCameras() {
  std::vector<Eigen::Matrix4d> cameras;
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 6; ++col) {
      Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
      const double yaw = (col - 2.5) * 0.04, pitch = (row - 0.5) * 0.06;
      pose.block<3, 3>(0, 0) = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX())).toRotationMatrix();
      pose.block<3, 1>(0, 3) = Eigen::Vector3d((col - 2.5) * 0.25, (row - 0.5) * 0.3, 0.2 * (col % 2));
      cameras.push_back(pose);
    }
  }
  return cameras;
}

// The synthetic photos' size and focal length, and photo k's name.
constexpr int kWidth = 480, kHeight = 360;
constexpr double kFocal = 420;
std::string PhotoName(size_t k, const std::string& extension) {
  return StrCat("view_", k < 10 ? "0" : "", k, extension);
}

TEST(PosePipeline, RecoversKnownCamerasOfASyntheticScene) {
  const fs::path dir = MakeTestTempDir();
  const std::vector<Eigen::Matrix4d> truth = SyntheticCameras();
  const int width = kWidth, height = kHeight;
  const double focal = kFocal;
  fs::create_directories(dir / "photos");
  for (size_t k = 0; k < truth.size(); ++k) {
    WriteImage((dir / "photos" / PhotoName(k, ".png")).string(), RenderPlanes(truth[k], width, height, focal));
  }
  std::ofstream(dir / "photos" / "notes.txt") << "not an image";
  // What macOS leaves beside a copied photo: its resource fork, named like the photo.
  std::ofstream(dir / "photos" / "._view_00.png") << "Mac OS X        \x00\x05\x16\x07";
  PosePipelineOptions options;
  const PosePipelineReport report = RecoverPoses((dir / "photos").string(), (dir / "scene").string(), options);
  EXPECT_EQ(report.n_registered, truth.size());
  ASSERT_EQ(report.warnings.size(), 2u);  // the .txt file and the hidden one
  const std::string hidden = "._view_00.png (a hidden file)";
  EXPECT_TRUE(report.warnings[0].find(hidden) != std::string::npos ||
              report.warnings[1].find(hidden) != std::string::npos)
      << report.warnings[0] << "\n" << report.warnings[1];
  EXPECT_LT(report.mean_reprojection_error, 1.0);

  const LlffPosesBounds recovered = ReadLlffPosesBounds((dir / "scene" / "poses_bounds.npy").string());
  ASSERT_EQ(recovered.poses.size(), truth.size());
  std::vector<Eigen::Matrix4d> estimate;
  for (const Matrix35d& pose : recovered.poses) estimate.push_back(WorldFromCamFromLlff(pose));
  const CameraSetDifference errors = CompareCameraSets(estimate, truth);
  // Tolerances for 12 noise-free 480x360 views with 8-bit quantisation: COLMAP's bundle adjustment
  // typically lands within 0.05 degrees and 0.2 % here; ten times that margin still fails any
  // convention error (those are tens of degrees).
  EXPECT_LT(errors.mean_pairwise_rotation_deg, 0.5);
  EXPECT_LT(errors.mean_centre_offset, 0.02);
  EXPECT_NEAR(recovered.poses[0](2, 4) / focal, 1.0, 0.03);
  EXPECT_EQ(recovered.poses[0](1, 4), width);
  // Depth bounds, in the reference scale: the planes lie 1.2 to ~7 units away.
  EXPECT_GT(recovered.bounds[0](0) * errors.scale, 0.8);
  EXPECT_LT(recovered.bounds[0](1) * errors.scale, 9.0);
  // The scene loads; a rerun with the same photos reuses COLMAP's model.
  EXPECT_EQ(LoadLlffScene((dir / "scene").string()).views.size(), truth.size());
  EXPECT_TRUE(RecoverPoses((dir / "photos").string(), (dir / "scene").string(), options).reused);
}

// Phone photos stored sideways (EXIF orientation 6: the stored rows are the picture's columns,
// right to left) and a print export in CMYK, mixed with upright RGB ones: one model, every camera
// recovered, upright RGB images.
TEST(PosePipeline, SidewaysAndCmykPhotosJoinTheUprightOnes) {
  const fs::path dir = MakeTestTempDir();
  const std::vector<Eigen::Matrix4d> truth = SyntheticCameras();
  const int width = kWidth, height = kHeight;
  fs::create_directories(dir / "photos");
  for (size_t k = 0; k < truth.size(); ++k) {
    const Image picture = RenderPlanes(truth[k], width, height, kFocal);
    const std::string path = (dir / "photos" / PhotoName(k, ".jpg")).string();
    const bool sideways = k % 2 == 1;
    const int stored_width = sideways ? height : width, stored_height = sideways ? width : height;
    std::vector<uint8_t> pixels(static_cast<size_t>(stored_width) * stored_height * 3);
    for (int r = 0; r < stored_height; ++r) {
      for (int c = 0; c < stored_width; ++c) {
        const int x = sideways ? width - 1 - r : c, y = sideways ? c : r;
        for (int ch = 0; ch < 3; ++ch) {
          pixels[(static_cast<size_t>(r) * stored_width + c) * 3 + ch] =
              static_cast<uint8_t>(std::clamp(picture.at(x, y, ch), 0.0f, 1.0f) * 255 + 0.5f);
        }
      }
    }
    if (k % 4 == 2) {  // CMYK, inverted inks: cyan = 255 - red's absence = red, and no black
      std::vector<unsigned char> inks;
      for (size_t p = 0; p < pixels.size(); p += 3) inks.insert(inks.end(), {pixels[p], pixels[p + 1], pixels[p + 2], 255});
      ASSERT_TRUE(WriteCmykJpeg(path, stored_width, stored_height, inks));
      continue;
    }
    OIIO::ImageSpec spec(stored_width, stored_height, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("Orientation", sideways ? 6 : 1);
    spec.attribute("CompressionQuality", 95);
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) && out->close());
  }
  const PosePipelineReport report = RecoverPoses((dir / "photos").string(), (dir / "scene").string(), {});
  EXPECT_EQ(report.n_registered, truth.size());
  const LlffPosesBounds recovered = ReadLlffPosesBounds((dir / "scene" / "poses_bounds.npy").string());
  ASSERT_EQ(recovered.poses.size(), truth.size());
  std::vector<Eigen::Matrix4d> estimate;
  for (const Matrix35d& pose : recovered.poses) {
    estimate.push_back(WorldFromCamFromLlff(pose));
    EXPECT_EQ(pose(0, 4), height);  // upright: 360 rows of 480
    EXPECT_EQ(pose(1, 4), width);
  }
  const CameraSetDifference errors = CompareCameraSets(estimate, truth);
  EXPECT_LT(errors.mean_pairwise_rotation_deg, 0.5);
  EXPECT_LT(errors.mean_centre_offset, 0.02);
  const Scene scene = LoadLlffScene((dir / "scene").string());
  for (const View& view : scene.views) {
    EXPECT_EQ(view.camera.width, width) << view.name;
    EXPECT_EQ(view.camera.height, height) << view.name;
  }
  // The CMYK photo's scene image holds its colours (against the picture it was made from).
  const View& cmyk = scene.views[2];
  const Image picture = RenderPlanes(truth[2], width, height, kFocal);
  ASSERT_EQ(cmyk.image.channels, 3);
  double difference = 0;
  for (size_t i = 0; i < picture.pixels.size(); ++i) difference += std::abs(cmyk.image.pixels[i] - picture.pixels[i]);
  EXPECT_LT(difference / picture.pixels.size(), 0.05) << cmyk.name;
}

TEST(PosePipeline, NamesBadInput) {
  const fs::path dir = MakeTestTempDir();
  fs::create_directories(dir / "empty");
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "empty").string(), (dir / "out").string(), {}), "contains no images");
  fs::create_directories(dir / "text");
  std::ofstream(dir / "text" / "a.txt") << "x";
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "text").string(), (dir / "out").string(), {}), "contains no images");
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "missing").string(), (dir / "out").string(), {}), "image folder not found");
  fs::create_directories(dir / "few");
  WriteImage((dir / "few" / "a.png").string(), Image(8, 8, 3));
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "few").string(), (dir / "out").string(), {}), "at least 3");
  fs::create_directories(dir / "mixed");
  for (int k = 0; k < 4; ++k) WriteImage((dir / "mixed" / StrCat(k, ".png")).string(), Image(k == 2 ? 9 : 8, 8, 3));
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "mixed").string(), (dir / "out").string(), {}),
                     "mixed resolutions, from more than one camera or setting: 3 photos are 8x8 (0.png, 1.png, ...); "
                     "1 photo is 9x8 (2.png). Keep the photos of one size in the folder");
  // One size, two cameras by their EXIF: refused naming both; photos that name none join either.
  fs::create_directories(dir / "two_cameras");
  for (int k = 0; k < 5; ++k) {
    const std::string path = (dir / "two_cameras" / StrCat(k, ".jpg")).string();
    OIIO::ImageSpec spec(8, 8, 3, OIIO::TypeDesc::UINT8);
    if (k != 4) spec.attribute("Make", k == 3 ? "Canon" : "Apple");
    if (k != 4) spec.attribute("Model", k == 3 ? "Canon EOS R5" : "iPhone 12");
    const std::vector<uint8_t> pixels(8 * 8 * 3, 100);
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) && out->close());
  }
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "two_cameras").string(), (dir / "out").string(), {}),
                     "two_cameras: photos from more than one camera: 3 photos are from Apple iPhone 12 (0.jpg, "
                     "1.jpg, ...); 1 photo is from Canon EOS R5 (3.jpg)");
  fs::create_directories(dir / "broken");
  for (int k = 0; k < 3; ++k) WriteImage((dir / "broken" / StrCat(k, ".png")).string(), Image(8, 8, 3));
  std::ofstream(dir / "broken" / "3.jpg") << "garbage";
  EXPECT_INPUT_ERROR(RecoverPoses((dir / "broken").string(), (dir / "out").string(), {}), "3.jpg: cannot read image");
  EXPECT_FALSE(fs::exists(dir / "out" / "poses_bounds.npy"));
}

}  // namespace
}  // namespace nerf
