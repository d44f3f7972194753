#include "nerf/core/rendered_image.h"

#include <cmath>
#include <stdexcept>

namespace nerf {

RenderedImage::RenderedImage(int width, int height)
    : rgb(width, height, 3),
      depth(static_cast<size_t>(width) * height),
      disparity(static_cast<size_t>(width) * height),
      opacity(static_cast<size_t>(width) * height) {}

double MeanSquaredError(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels) {
    throw std::invalid_argument("MeanSquaredError: images differ in size");
  }
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    const double d = static_cast<double>(a.pixels[i]) - b.pixels[i];
    sum += d * d;
  }
  return sum / a.pixels.size();
}

double Psnr(double mse) { return -10.0 * std::log10(mse); }

}  // namespace nerf
