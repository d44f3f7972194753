#include "sfm/undistortion.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "util/error.h"

namespace nerf {
namespace {

// Output pixel centres along the border, plus a coarse interior grid (so that a lens whose
// distortion is not monotone in the radius is still checked inside).
std::vector<cv::Point2d> CheckPoints(int width, int height) {
  std::vector<cv::Point2d> points;
  for (int x = 0; x < width; ++x) {
    points.emplace_back(x + 0.5, 0.5);
    points.emplace_back(x + 0.5, height - 0.5);
  }
  for (int y = 0; y < height; ++y) {
    points.emplace_back(0.5, y + 0.5);
    points.emplace_back(width - 0.5, y + 0.5);
  }
  for (int j = 1; j < 16; ++j) {
    for (int i = 1; i < 16; ++i) points.emplace_back(width * i / 16.0, height * j / 16.0);
  }
  return points;
}

// Whether every check point of the pinhole with this focal lands inside the photo (within half a
// pixel of its border, where cv::remap still has a pixel to interpolate from).
bool FitsInside(const LensCamera& lens, double focal, const std::vector<cv::Point2d>& points) {
  for (const cv::Point2d& p : points) {
    double px, py;
    ProjectNormalized(lens, (p.x - 0.5 * lens.width) / focal, (p.y - 0.5 * lens.height) / focal, &px, &py);
    if (!(px >= 0.0 && px <= lens.width && py >= 0.0 && py <= lens.height)) return false;
  }
  return true;
}

}  // namespace

UndistortedPinhole MakeUndistortedPinhole(const LensCamera& lens) {
  CheckInput(lens.width > 0 && lens.height > 0 && lens.fx > 0 && lens.fy > 0, lens.model_name,
             "camera has no valid size or focal length");
  UndistortedPinhole pinhole;
  pinhole.width = lens.width;
  pinhole.height = lens.height;
  pinhole.cx = 0.5 * lens.width;
  pinhole.cy = 0.5 * lens.height;
  const double base = std::sqrt(lens.fx * lens.fy);
  const std::vector<cv::Point2d> points = CheckPoints(lens.width, lens.height);
  double lo = 1.0, hi = 1.0;
  if (!FitsInside(lens, base, points)) {
    // Zoom in until it fits: bisect between a zoom that does not and one that does.
    while (!FitsInside(lens, base * hi, points)) {
      lo = hi;
      hi *= 1.5;
      CheckInput(hi < 100, lens.model_name, "camera's distortion leaves no valid undistorted region");
    }
    for (int iteration = 0; iteration < 40; ++iteration) {
      const double mid = 0.5 * (lo + hi);
      (FitsInside(lens, base * mid, points) ? hi : lo) = mid;
    }
  }
  pinhole.zoom = hi;
  pinhole.focal = base * hi;
  return pinhole;
}

double MaxDistortionShift(const LensCamera& lens) {
  double shift = 0;
  for (const cv::Point2d& p : CheckPoints(lens.width, lens.height)) {
    const double u = (p.x - lens.cx) / lens.fx, v = (p.y - lens.cy) / lens.fy;
    double px, py;
    ProjectNormalized(lens, u, v, &px, &py);
    shift = std::max(shift, std::hypot(px - p.x, py - p.y));
  }
  return shift;
}

void UndistortionMaps(const LensCamera& lens, const UndistortedPinhole& pinhole, cv::Mat* map_x, cv::Mat* map_y) {
  map_x->create(pinhole.height, pinhole.width, CV_32FC1);
  map_y->create(pinhole.height, pinhole.width, CV_32FC1);
  cv::parallel_for_(cv::Range(0, pinhole.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* mx = map_x->ptr<float>(y);
      float* my = map_y->ptr<float>(y);
      for (int x = 0; x < pinhole.width; ++x) {
        double px, py;
        ProjectNormalized(lens, (x + 0.5 - pinhole.cx) / pinhole.focal, (y + 0.5 - pinhole.cy) / pinhole.focal, &px, &py);
        // COLMAP's pixel centres are at +0.5, OpenCV's at integers.
        mx[x] = static_cast<float>(px - 0.5);
        my[x] = static_cast<float>(py - 0.5);
      }
    }
  });
}

cv::Mat UndistortPhoto(const cv::Mat& photo, const cv::Mat& map_x, const cv::Mat& map_y) {
  cv::Mat out;
  cv::remap(photo, out, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace nerf
