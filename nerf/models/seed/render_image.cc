#include "nerf/models/seed/render_image.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace nerf {

RenderedImage RenderImage(const NerfRenderer<float>& renderer, const float* params,
                          const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                          const RaySpace& space, int chunk_rays) {
  const int n_pixels = camera.width * camera.height;
  RenderedImage out(camera.width, camera.height);
  const int n_chunks = (n_pixels + chunk_rays - 1) / chunk_rays;
#pragma omp parallel
  {
    NerfRenderer<float>::Workspace workspace;
    std::vector<Ray<float>> rays;
    std::vector<uint64_t> ids;
    std::vector<RayRenderOutput<float>> coarse, fine;
#pragma omp for schedule(dynamic, 4)
    for (int c = 0; c < n_chunks; ++c) {
      const int first = c * chunk_rays;
      const int count = std::min(chunk_rays, n_pixels - first);
      rays.resize(count);
      ids.resize(count);
      for (int k = 0; k < count; ++k) {
        const int p = first + k;
        rays[k] = CastRay<float>(
            CameraRay(camera, world_from_cam, p % camera.width, p / camera.width, space));
        ids[k] = p;
      }
      coarse.resize(count);
      fine.resize(count);
      renderer.Forward(params, rays.data(), count, ids.data(), 0, RenderMode{false, false},
                       &workspace, coarse.data(), renderer.has_fine() ? fine.data() : nullptr);
      const std::vector<RayRenderOutput<float>>& result = renderer.has_fine() ? fine : coarse;
      for (int k = 0; k < count; ++k) {
        const int p = first + k;
        for (int ch = 0; ch < 3; ++ch) out.rgb.pixels[3 * p + ch] = std::clamp(result[k].rgb[ch], 0.0f, 1.0f);
        out.depth[p] = result[k].depth;
        out.disparity[p] = result[k].disp;
        out.opacity[p] = result[k].acc;
      }
    }
  }
  return out;
}

}  // namespace nerf
