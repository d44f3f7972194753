#include "pipeline/mesh_raster.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace nerf {

MeshRaster DrawMesh(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles,
                    const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam) {
  const int w = camera.width, h = camera.height;
  MeshRaster raster;
  raster.depth.assign(static_cast<size_t>(w) * h, std::numeric_limits<float>::infinity());
  raster.triangle.assign(static_cast<size_t>(w) * h, 0);
  raster.weights.assign(2 * static_cast<size_t>(w) * h, 0.0f);
  std::vector<float>* depth = &raster.depth;
  std::vector<uint32_t>* primitive = &raster.triangle;
  std::vector<float>* uvs = &raster.weights;
  const Eigen::Matrix4d cam_from_world = world_from_cam.inverse();
  std::vector<Eigen::Vector3d> projected(vertices.size());  // pixel x, y and z-depth
  for (size_t k = 0; k < vertices.size(); ++k) {
    const Eigen::Vector3d c = (cam_from_world * vertices[k].homogeneous()).head<3>();
    const double z = -c.z();  // OpenGL camera: looks down -z, y up
    projected[k] = Eigen::Vector3d(camera.fx * c.x() / z + camera.cx, -camera.fy * c.y() / z + camera.cy, z);
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3i& tri = triangles[t];
    const Eigen::Vector3d &a = projected[tri[0]], &b = projected[tri[1]], &c = projected[tri[2]];
    if (a.z() <= 1e-6 || b.z() <= 1e-6 || c.z() <= 1e-6) continue;
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(area) < 1e-18) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}) - 0.5)));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}) - 0.5)));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}) - 0.5)));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}) - 0.5)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double l1 = ((px - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (py - a.y())) / area;
        const double l2 = ((b.x() - a.x()) * (py - a.y()) - (px - a.x()) * (b.y() - a.y())) / area;
        const double l0 = 1 - l1 - l2;
        if (l0 < 0 || l1 < 0 || l2 < 0) continue;
        // Perspective-correct weights: interpolate 1 / z.
        const double inv = l0 / a.z() + l1 / b.z() + l2 / c.z();
        const float z = static_cast<float>(1 / inv);
        const size_t p = static_cast<size_t>(y) * w + x;
        if (z >= (*depth)[p]) continue;
        (*depth)[p] = z;
        (*primitive)[p] = static_cast<uint32_t>(t);
        (*uvs)[2 * p] = static_cast<float>(l1 / b.z() / inv);
        (*uvs)[2 * p + 1] = static_cast<float>(l2 / c.z() / inv);
      }
    }
  }
  return raster;
}

}  // namespace nerf
