#include "nerf/cameras/rays.h"

#include "nerf/core/kernels.h"

namespace nerf {

Ray<double> CameraRay(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam, double i,
                      double j, const RaySpace& space) {
  // Through the pixel's centre: pixel (i, j) covers [i, i + 1) x [j, j + 1) of the image plane.
  const Eigen::Vector3d dir_cam((i + 0.5 - camera.cx) / camera.fx, -(j + 0.5 - camera.cy) / camera.fy, -1.0);
  const Eigen::Vector3d dir = world_from_cam.block<3, 3>(0, 0) * dir_cam;
  const Eigen::Vector3d origin = world_from_cam.block<3, 1>(0, 3);
  const Eigen::Vector3d viewdir = dir.normalized();
  Ray<double> ray;
  double in[6] = {origin.x(), origin.y(), origin.z(), dir.x(), dir.y(), dir.z()};
  double out[6];
  if (space.ndc) {
    NdcRay{space.ndc_width, space.ndc_height, space.ndc_fx, space.ndc_fy, space.ndc_near}(in, out);
  } else {
    std::copy(in, in + 6, out);
  }
  for (int k = 0; k < 3; ++k) {
    ray.origin[k] = out[k];
    ray.direction[k] = out[3 + k];
    ray.viewdir[k] = viewdir[k];
  }
  ray.near = space.near;
  ray.far = space.far;
  return ray;
}

RaySpace NdcSpaceOf(const PinholeCamera& camera) {
  RaySpace space;
  space.ndc = true;
  space.near = 0.0;
  space.far = 1.0;
  space.ndc_width = camera.width;
  space.ndc_height = camera.height;
  space.ndc_fx = camera.fx;
  space.ndc_fy = camera.fy;
  space.ndc_near = 1.0;
  return space;
}

}  // namespace nerf
