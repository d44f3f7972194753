// Renders whole images from a trained seed NeRF (no perturbation, no noise), both cores busy.
#ifndef NERF_MODELS_SEED_RENDER_IMAGE_H_
#define NERF_MODELS_SEED_RENDER_IMAGE_H_

#include <Eigen/Core>
#include <vector>

#include "nerf/core/rendered_image.h"
#include "nerf/models/seed/nerf_renderer.h"

namespace nerf {

RenderedImage RenderImage(const NerfRenderer<float>& renderer, const float* params,
                          const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                          const RaySpace& space, int chunk_rays = 64);

}  // namespace nerf

#endif  // NERF_MODELS_SEED_RENDER_IMAGE_H_
