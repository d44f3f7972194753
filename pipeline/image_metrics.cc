#include "pipeline/image_metrics.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace nerf {

namespace {

// Mean of the SSIM map over `region`, averaged over channels.
double MeanSsim(const Image& a, const Image& b, const cv::Rect& region) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels) {
    throw std::invalid_argument("Ssim: images differ in size");
  }
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  double total = 0;
  for (int c = 0; c < a.channels; ++c) {
    cv::Mat x(a.height, a.width, CV_64F), y(a.height, a.width, CV_64F);
    for (int r = 0; r < a.height; ++r) {
      for (int col = 0; col < a.width; ++col) {
        x.at<double>(r, col) = a.at(col, r, c);
        y.at<double>(r, col) = b.at(col, r, c);
      }
    }
    auto blur = [](const cv::Mat& m) {
      cv::Mat out;
      cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REFLECT);
      return out;
    };
    const cv::Mat mu_x = blur(x), mu_y = blur(y);
    const cv::Mat sxx = blur(x.mul(x)) - mu_x.mul(mu_x);
    const cv::Mat syy = blur(y.mul(y)) - mu_y.mul(mu_y);
    const cv::Mat sxy = blur(x.mul(y)) - mu_x.mul(mu_y);
    cv::Mat numerator = (2 * mu_x.mul(mu_y) + c1).mul(2 * sxy + c2);
    cv::Mat denominator = (mu_x.mul(mu_x) + mu_y.mul(mu_y) + c1).mul(sxx + syy + c2);
    cv::Mat map;
    cv::divide(numerator, denominator, map);
    total += cv::mean(map(region))[0];
  }
  return total / a.channels;
}

}  // namespace

double Ssim(const Image& a, const Image& b) { return MeanSsim(a, b, cv::Rect(0, 0, a.width, a.height)); }

double SsimInterior(const Image& a, const Image& b, int margin) {
  if (a.width <= 2 * margin || a.height <= 2 * margin) throw std::invalid_argument("SsimInterior: image too small");
  return MeanSsim(a, b, cv::Rect(margin, margin, a.width - 2 * margin, a.height - 2 * margin));
}

double SsimOver(const Image& a, const Image& b, int x, int y, int width, int height) {
  if (x < 0 || y < 0 || width < 1 || height < 1 || x + width > a.width || y + height > a.height) {
    throw std::invalid_argument("SsimOver: region outside the image");
  }
  return MeanSsim(a, b, cv::Rect(x, y, width, height));
}

}  // namespace nerf
