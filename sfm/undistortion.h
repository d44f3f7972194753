// Lens undistortion of photos to the pinhole camera NeRF's rays assume.
//
// The undistorted camera keeps the photo's size, puts the principal point at the image centre and
// has one focal length (as LLFF's poses_bounds.npy and a single hwf require): f' = zoom *
// sqrt(fx fy), with the smallest zoom >= 1 that keeps every output pixel inside the photo (no blank
// border; the part of the photo outside the valid region is cropped away). Each output pixel
// (x, y) looks along u = (x + 0.5 - W / 2) / f', v = (y + 0.5 - H / 2) / f' and takes the photo's
// colour where the lens model projects that direction (bicubic, by cv::remap).
#ifndef SFM_UNDISTORTION_H_
#define SFM_UNDISTORTION_H_

#include <opencv2/core.hpp>

#include "sfm/lens_distortion.h"

namespace nerf {

struct UndistortedPinhole {
  int width = 0, height = 0;
  double focal = 0;  // fx = fy
  double cx = 0, cy = 0;
  double zoom = 1;   // focal / sqrt(fx fy) of the lens camera
};

// The undistorted camera of `lens` (see above).
UndistortedPinhole MakeUndistortedPinhole(const LensCamera& lens);

// The largest distance, in pixels of the photo, between where the lens model and the plain pinhole
// (fx, fy, cx, cy without distortion) put the same direction, over the image border.
double MaxDistortionShift(const LensCamera& lens);

// The source coordinates (OpenCV's convention: pixel centres at integers) of every output pixel of
// `pinhole` in a photo taken with `lens` (CV_32FC1 maps for cv::remap).
void UndistortionMaps(const LensCamera& lens, const UndistortedPinhole& pinhole, cv::Mat* map_x, cv::Mat* map_y);

// The undistorted photo (8-bit, any channel count); `photo` must have the lens camera's size.
cv::Mat UndistortPhoto(const cv::Mat& photo, const cv::Mat& map_x, const cv::Mat& map_y);

}  // namespace nerf

#endif  // SFM_UNDISTORTION_H_
