// Image quality metrics for evaluation: PSNR and SSIM (Wang et al. 2004: 11x11 Gaussian window,
// sigma 1.5, K1 = 0.01, K2 = 0.03, data range 1, mean over channels), as NeRF papers report them.
#ifndef PIPELINE_IMAGE_METRICS_H_
#define PIPELINE_IMAGE_METRICS_H_

#include "datasets/image.h"

namespace nerf {

double Ssim(const Image& a, const Image& b);

// The mean of SSIM's map over the pixels at least `margin` from the border (images that are a
// window of a larger image, cut with that margin: the same values as in the larger image's map).
double SsimInterior(const Image& a, const Image& b, int margin);

// The mean of SSIM's map over the rectangle [x, x + width) x [y, y + height) of the images.
double SsimOver(const Image& a, const Image& b, int x, int y, int width, int height);

}  // namespace nerf

#endif  // PIPELINE_IMAGE_METRICS_H_
