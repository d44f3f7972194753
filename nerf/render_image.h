// Renders whole images from a trained model (no perturbation, no noise), both cores busy.
#ifndef NERF_RENDER_IMAGE_H_
#define NERF_RENDER_IMAGE_H_

#include <Eigen/Core>
#include <vector>

#include "datasets/image.h"
#include "nerf/nerf_renderer.h"

namespace nerf {

struct RenderedImage {
  RenderedImage() = default;
  RenderedImage(int width, int height);  // zero-filled, all channels
  Image rgb;                  // 3 channels, clamped to [0, 1]
  std::vector<float> depth;   // per pixel (in ray-space depth: NDC depth for NDC scenes)
  std::vector<float> disparity;
  std::vector<float> opacity;  // acc
};

RenderedImage RenderImage(const NerfRenderer<float>& renderer, const float* params,
                          const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                          const RaySpace& space, int chunk_rays = 64);

// Mean squared error over all channels, and PSNR = -10 log10(MSE).
double MeanSquaredError(const Image& a, const Image& b);
double Psnr(double mse);

}  // namespace nerf

#endif  // NERF_RENDER_IMAGE_H_
