// Camera rays as nerf-pytorch's get_rays makes them, but through pixel centres, and NDC rays for
// forward-facing scenes.
//
// Pixel (i, j) (column, row) gets the camera-space direction ((i + 0.5 - cx) / fx, -(j + 0.5 - cy) /
// fy, -1) in our OpenGL camera axes: through the pixel's centre, as Blender renders it and COLMAP's
// principal point assumes. nerf-pytorch goes through the corner (i - cx), half a pixel off in every
// view, in a direction that turns with the camera, so no single scene matches all views (figures in
// docs/EVIDENCE.md). The world
// direction is R * dir, unnormalised; `viewdir` is its normalised copy, taken before NDC as in
// nerf-pytorch.
#ifndef NERF_CAMERAS_RAYS_H_
#define NERF_CAMERAS_RAYS_H_

#include <Eigen/Core>

#include "datasets/scene.h"

namespace nerf {

template <typename T>
struct Ray {
  T origin[3];
  T direction[3];
  T viewdir[3];
  T near;
  T far;
};

// The point at ray parameter t: origin + t * direction (every sampler's and renderer's sample).
template <typename T>
inline void PointOnRay(const Ray<T>& ray, T t, T point[3]) {
  for (int k = 0; k < 3; ++k) point[k] = ray.origin[k] + t * ray.direction[k];
}

// How rays of a prepared scene are made: pinhole rays between near and far, or NDC rays (then
// near = 0, far = 1 in NDC depth) using the camera of the NDC space.
struct RaySpace {
  bool ndc = false;
  double near = 0.0;
  double far = 1.0;
  // The camera that defines NDC (width, height, fx, fy); near plane at z = -1 as in nerf-pytorch.
  double ndc_width = 0, ndc_height = 0, ndc_fx = 0, ndc_fy = 0;
  double ndc_near = 1.0;
  // Unbounded 360 scene: samples are contracted (nerf/rendering/scene_contraction.h); the unit cube around
  // the subject is kept as it is, and rays run from near to far = infinity.
  bool contracted = false;
};

// The NDC space that `camera` defines (near plane at z = -1, depth in [0, 1]), as forward-facing
// scenes use it.
RaySpace NdcSpaceOf(const PinholeCamera& camera);

Ray<double> CameraRay(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam, double i,
                      double j, const RaySpace& space);

template <typename To, typename From>
Ray<To> CastRay(const Ray<From>& ray) {
  Ray<To> out;
  for (int k = 0; k < 3; ++k) {
    out.origin[k] = To(ray.origin[k]);
    out.direction[k] = To(ray.direction[k]);
    out.viewdir[k] = To(ray.viewdir[k]);
  }
  out.near = To(ray.near);
  out.far = To(ray.far);
  return out;
}

}  // namespace nerf

#endif  // NERF_CAMERAS_RAYS_H_
