// A mesh drawn from a pinhole camera by a z-buffer over its triangles: per pixel the z-depth of the
// nearest triangle, which one, and where on it. What the tests and bench/mesh_quality compare an
// exported mesh with (Open3D 0.16's RaycastingScene, as Debian builds it, finds no hit for any ray).
#ifndef PIPELINE_MESH_RASTER_H_
#define PIPELINE_MESH_RASTER_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "datasets/scene.h"

namespace nerf {

struct MeshRaster {
  std::vector<float> depth;        // z-depth along the camera's view axis; infinity where no triangle
  std::vector<uint32_t> triangle;  // the nearest triangle's index
  std::vector<float> weights;      // 2 per pixel: the barycentric weights of its second and third vertices
};

// Pixel centres at i + 0.5 (as CameraRay), OpenGL camera axes, perspective-correct weights.
MeshRaster DrawMesh(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles,
                    const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam);

}  // namespace nerf

#endif  // PIPELINE_MESH_RASTER_H_
