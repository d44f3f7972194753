// Undistortion known answers: photos rendered through a lens with known distortion (Gaussian dots
// at the pixels the lens model puts known directions at) come out as the pinhole camera's photos,
// every dot where the pinhole projects its direction.
#include "sfm/undistortion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {

struct Dot {
  double u, v;  // pinhole direction
};

// Dots on a grid of directions that the undistorted pinhole sees, 6 px inside its border.
std::vector<Dot> DotsSeenBy(const UndistortedPinhole& pinhole) {
  std::vector<Dot> dots;
  for (int j = 0; j <= 8; ++j) {
    for (int i = 0; i <= 10; ++i) {
      const double x = 6 + (pinhole.width - 12) * i / 10.0, y = 6 + (pinhole.height - 12) * j / 8.0;
      dots.push_back({(x - pinhole.cx) / pinhole.focal, (y - pinhole.cy) / pinhole.focal});
    }
  }
  return dots;
}

// The photo through the lens: each dot a Gaussian (sigma 1.2 px) at its distorted pixel.
cv::Mat RenderThroughLens(const LensCamera& lens, const std::vector<Dot>& dots) {
  cv::Mat photo(lens.height, lens.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (const Dot& dot : dots) {
    double px, py;
    ProjectNormalized(lens, dot.u, dot.v, &px, &py);
    for (int y = static_cast<int>(py) - 6; y <= static_cast<int>(py) + 6; ++y) {
      for (int x = static_cast<int>(px) - 6; x <= static_cast<int>(px) + 6; ++x) {
        if (x < 0 || y < 0 || x >= lens.width || y >= lens.height) continue;
        const double d2 = std::pow(x + 0.5 - px, 2) + std::pow(y + 0.5 - py, 2);
        const double value = 255.0 * std::exp(-d2 / (2 * 1.2 * 1.2));
        cv::Vec3b& pixel = photo.at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) pixel[c] = static_cast<uint8_t>(std::min(255.0, pixel[c] + value));
      }
    }
  }
  return photo;
}

// Intensity centroid (pixel-centre convention of COLMAP: +0.5) within 5 px of `expected`.
cv::Point2d Centroid(const cv::Mat& image, cv::Point2d expected) {
  double sum = 0, sx = 0, sy = 0;
  for (int y = static_cast<int>(expected.y) - 5; y <= static_cast<int>(expected.y) + 5; ++y) {
    for (int x = static_cast<int>(expected.x) - 5; x <= static_cast<int>(expected.x) + 5; ++x) {
      if (x < 0 || y < 0 || x >= image.cols || y >= image.rows) continue;
      const double w = image.at<cv::Vec3b>(y, x)[1];
      sum += w;
      sx += w * (x + 0.5);
      sy += w * (y + 0.5);
    }
  }
  return sum > 0 ? cv::Point2d(sx / sum, sy / sum) : cv::Point2d(-1e9, -1e9);
}

void ExpectDotsWherePinholeProjects(const LensCamera& lens) {
  const UndistortedPinhole pinhole = MakeUndistortedPinhole(lens);
  EXPECT_EQ(pinhole.width, lens.width);
  EXPECT_EQ(pinhole.height, lens.height);
  EXPECT_DOUBLE_EQ(pinhole.cx, 0.5 * lens.width);
  EXPECT_GE(pinhole.zoom, 1.0);
  const std::vector<Dot> dots = DotsSeenBy(pinhole);
  const cv::Mat photo = RenderThroughLens(lens, dots);
  cv::Mat map_x, map_y;
  UndistortionMaps(lens, pinhole, &map_x, &map_y);
  const cv::Mat undistorted = UndistortPhoto(photo, map_x, map_y);
  double worst = 0, sum = 0;
  for (const Dot& dot : dots) {
    const cv::Point2d expected(pinhole.focal * dot.u + pinhole.cx, pinhole.focal * dot.v + pinhole.cy);
    const cv::Point2d found = Centroid(undistorted, expected);
    const double error = std::hypot(found.x - expected.x, found.y - expected.y);
    worst = std::max(worst, error);
    sum += error;
  }
  EXPECT_LT(worst, 0.5) << lens.model_name;  // the requirement
  ::testing::Test::RecordProperty("worst_dot_error_px_" + lens.model_name, std::to_string(worst));
  EXPECT_LT(sum / dots.size(), 0.1) << lens.model_name;
  // No blank border: every output pixel samples inside the photo; and the zoom is the least that
  // achieves it (a slightly wider view would reach outside).
  double lowest = 1e9, highest = -1e9;
  for (int y = 0; y < map_x.rows; ++y) {
    for (int x = 0; x < map_x.cols; ++x) {
      lowest = std::min({lowest, static_cast<double>(map_x.at<float>(y, x)), static_cast<double>(map_y.at<float>(y, x))});
      highest = std::max(highest, static_cast<double>(map_x.at<float>(y, x)) - (lens.width - 1));
      highest = std::max(highest, static_cast<double>(map_y.at<float>(y, x)) - (lens.height - 1));
    }
  }
  EXPECT_GE(lowest, -0.5 - 1e-3);
  EXPECT_LE(highest, 0.5 + 1e-3);
  if (pinhole.zoom > 1.0) {
    UndistortedPinhole wider = pinhole;
    wider.focal *= 0.99;
    UndistortionMaps(lens, wider, &map_x, &map_y);
    double min_x = 0;
    cv::minMaxLoc(map_x, &min_x);
    double min_y = 0;
    cv::minMaxLoc(map_y, &min_y);
    EXPECT_LT(std::min(min_x, min_y), -0.5);
  }
}

TEST(Undistortion, SimpleRadialPhoneLensIsRecoveredToPinhole) {
  // k1 = 0.06, common for phone photos: the corners move by ~15 px at 640x480.
  const LensCamera lens = LensCameraFromColmap("SIMPLE_RADIAL", 640, 480, {500, 320, 240, 0.06});
  EXPECT_NEAR(MaxDistortionShift(lens), 500 * std::hypot(319.5 / 500, 239.5 / 500) * 0.06 *
                                            (std::pow(319.5 / 500, 2) + std::pow(239.5 / 500, 2)),
              0.01);
  ExpectDotsWherePinholeProjects(lens);
}

TEST(Undistortion, OpenCvLensWithTangentialTermsAndOffCentrePrincipalPoint) {
  ExpectDotsWherePinholeProjects(
      LensCameraFromColmap("OPENCV", 640, 480, {510, 495, 318.2, 243.7, -0.08, 0.01, 0.001, -0.0005}));
}

TEST(Undistortion, FisheyeAndPinholeModels) {
  ExpectDotsWherePinholeProjects(LensCameraFromColmap("OPENCV_FISHEYE", 480, 360, {300, 300, 240, 180, 0.05, 0.01, 0, 0}));
  const LensCamera pinhole = LensCameraFromColmap("PINHOLE", 320, 240, {300, 300, 160, 120});
  EXPECT_TRUE(pinhole.IsPinhole());
  EXPECT_NEAR(MaxDistortionShift(pinhole), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(MakeUndistortedPinhole(pinhole).zoom, 1.0);
}

TEST(Undistortion, NamesUnsupportedModelsAndBadParameters) {
  EXPECT_INPUT_ERROR(LensCameraFromColmap("FOV", 320, 240, {300, 300, 160, 120, 0.1}), "FOV cannot be undistorted");
  EXPECT_INPUT_ERROR(LensCameraFromColmap("SIMPLE_RADIAL", 320, 240, {300, 160, 120}), "needs 4 parameters");
}

}  // namespace
}  // namespace nerf
