// A synthetic scene for the pose pipeline's tests: textured planes (a back wall, a floor and two
// side walls) rendered through a pinhole camera, so COLMAP has features to match.
#ifndef SFM_SYNTHETIC_SCENE_TEST_UTIL_H_
#define SFM_SYNTHETIC_SCENE_TEST_UTIL_H_

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "datasets/image.h"
#include "util/test_texture.h"

namespace nerf {

// Renders the planes z = -4 (back), y = -1.2 (floor), x = -2.5 and x = 2.5 (walls).
inline Image RenderPlanes(const Eigen::Matrix4d& world_from_cam, int width, int height, double focal) {
  Image image(width, height, 3);
  const Eigen::Vector3d origin = world_from_cam.block<3, 1>(0, 3);
  for (int j = 0; j < height; ++j) {
    for (int i = 0; i < width; ++i) {
      const Eigen::Vector3d dir = world_from_cam.block<3, 3>(0, 0) *
                                  Eigen::Vector3d((i + 0.5 - width / 2.0) / focal, -(j + 0.5 - height / 2.0) / focal, -1);
      double best = 1e9;
      Eigen::Vector2d uv(0, 0);
      int plane = -1;
      auto hit = [&](int axis, double value, int id, int u_axis, int v_axis) {
        if (std::abs(dir[axis]) < 1e-9) return;
        const double t = (value - origin[axis]) / dir[axis];
        if (t > 0 && t < best) {
          best = t;
          const Eigen::Vector3d p = origin + t * dir;
          uv = Eigen::Vector2d(p[u_axis], p[v_axis]);
          plane = id;
        }
      };
      hit(2, -4.0, 0, 0, 1);
      hit(1, -1.2, 1, 0, 2);
      hit(0, -2.5, 2, 2, 1);
      hit(0, 2.5, 3, 2, 1);
      for (int c = 0; c < 3; ++c) {
        image.at(i, j, c) = plane < 0 ? 0.5f : static_cast<float>(Noise(uv[0], uv[1], 10 * plane + c));
      }
    }
  }
  return image;
}

}  // namespace nerf

#endif  // SFM_SYNTHETIC_SCENE_TEST_UTIL_H_
