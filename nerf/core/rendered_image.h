// A rendered view (colour, depth, disparity, opacity), whichever model rendered it, and the image
// error measures every figure uses: MSE over all channels and PSNR = -10 log10(MSE).
#ifndef NERF_CORE_RENDERED_IMAGE_H_
#define NERF_CORE_RENDERED_IMAGE_H_

#include <vector>

#include "datasets/image.h"

namespace nerf {

struct RenderedImage {
  RenderedImage() = default;
  RenderedImage(int width, int height);  // zero-filled, all channels
  Image rgb;                  // 3 channels, clamped to [0, 1]
  std::vector<float> depth;   // per pixel (in ray-space depth: NDC depth for NDC scenes)
  std::vector<float> disparity;
  std::vector<float> opacity;  // acc
};

double MeanSquaredError(const Image& a, const Image& b);
double Psnr(double mse);

}  // namespace nerf

#endif  // NERF_CORE_RENDERED_IMAGE_H_
