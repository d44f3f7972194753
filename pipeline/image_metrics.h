// Image quality metrics for evaluation: PSNR and SSIM (Wang et al. 2004: 11x11 Gaussian window,
// sigma 1.5, K1 = 0.01, K2 = 0.03, data range 1, mean over channels), as NeRF papers report them.
#ifndef PIPELINE_IMAGE_METRICS_H_
#define PIPELINE_IMAGE_METRICS_H_

#include "datasets/image.h"

namespace nerf {

double Ssim(const Image& a, const Image& b);

}  // namespace nerf

#endif  // PIPELINE_IMAGE_METRICS_H_
