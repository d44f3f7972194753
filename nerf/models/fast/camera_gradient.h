// The gradient of the fast model's training objective (nerf/models/fast/fast_loss.h) with respect to the
// cameras (nerf/cameras/camera_refinement.h), by the chain
//
//   camera parameters --CorrectedRayFunctor (Jets)--> ray origin, direction, SH(view direction)
//   ray --(x = o + t d, contraction, box)--> sample grid coordinates
//   grid coordinates --HashGrid::PositionBackward--> and SH --colour MLP backward--> loss.
//
// The samples' ray parameters t (and their lengths) stay fixed while the ray moves, as the samples'
// geometry does for the field's gradient.
#ifndef NERF_MODELS_FAST_CAMERA_GRADIENT_H_
#define NERF_MODELS_FAST_CAMERA_GRADIENT_H_

#include <vector>

#include "nerf/cameras/camera_refinement.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/core/jet_eval.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/rendering/ray_marching.h"
#include "nerf/rendering/scene_contraction.h"

namespace nerf {

// Where each ray of a step comes from.
struct RayCameras {
  std::vector<int> view;     // index into the scene's views
  std::vector<int> camera;   // index into the CameraCorrections
  std::vector<float> pixel;  // (i, j) per ray
};

// d L / d (origin, direction) of one ray in ray space (6 values), from d L / d the grid coordinates
// of its n samples at ray parameters t (3 per sample).
template <typename T>
void RayGradientFromSamples(const Ray<float>& ray, const float* t, int n, const SamplingBox& box, const T* d_unit,
                            T* d_ray) {
  for (int k = 0; k < 6; ++k) d_ray[k] = T(0);
  for (int s = 0; s < n; ++s) {
    T g[3];
    for (int k = 0; k < 3; ++k) g[k] = d_unit[3 * s + k] / T(box.max[k] - box.min[k]);
    if (box.contracted) {
      float x[3];
      PointOnRay(ray, t[s], x);
      const T p[3] = {T(x[0]), T(x[1]), T(x[2])};
      const T g_contracted[3] = {g[0], g[1], g[2]};
      BackpropThrough<3, 3>(ContractPoint(), p, g_contracted, g);
    }
    for (int k = 0; k < 3; ++k) {
      d_ray[k] += g[k];
      d_ray[3 + k] += T(t[s]) * g[k];
    }
  }
}

// d L / d p (kCameraParams) of the camera of one ray, from d L / d (origin, direction, SH) of the
// ray (kCorrectedRayOutputs values).
inline void CameraGradientOfRay(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam, double i, double j,
                                const RaySpace& space, const double* p, const double* d_ray, double* d_p) {
  BackpropThrough<kCameraParams, kCorrectedRayOutputs>(CorrectedRayFunctor{camera, world_from_cam, i, j, space}, p,
                                                      d_ray, d_p);
}

// The whole batch, serially: d L / d camera parameters added to `corrections` (after
// ZeroGradient), for samples placed on `rays` (samples.positions must be the rays' points at
// samples.t). The reference FastModel::Step's parallel pass is tested against.
template <typename T>
void FastBatchCameraGradient(const FastFieldLayout& layout, const T* params, const FastSamples& samples,
                             const std::vector<Ray<float>>& rays, const SamplingBox& box, const RayCameras& sources,
                             const PreparedScene& scene, CameraCorrections* corrections) {
  const FastField<T> field(layout);
  const int dims = layout.grid().config().output_dims();
  const size_t n = samples.n_samples();
  typename FastField<T>::Matrix features(dims, n);
  layout.grid().Forward(params, samples.positions.data(), n, features.data());
  std::vector<T> grads(layout.n_params(), T(0)), d_sh(SphericalHarmonics4::kOutputs * samples.n_rays());
  FastLossWorkspace<T> ws;
  FastChunkLossAndBackward(field, params, samples, 0, samples.n_rays(), features, &ws, grads.data(), d_sh.data());
  std::vector<T> d_positions(3 * n, T(0));
  if (n > 0) layout.grid().PositionBackward(params, samples.positions.data(), n, ws.d_features.data(), d_positions.data());
  corrections->ZeroGradient();
  for (int r = 0; r < samples.n_rays(); ++r) {
    const size_t first = samples.offsets[r];
    T d_ray[6];
    RayGradientFromSamples(rays[r], &samples.t[first], samples.counts[r], box, &d_positions[3 * first], d_ray);
    double g[kCorrectedRayOutputs];
    for (int k = 0; k < 6; ++k) g[k] = static_cast<double>(d_ray[k]);
    for (int k = 0; k < SphericalHarmonics4::kOutputs; ++k) g[6 + k] = static_cast<double>(d_sh[SphericalHarmonics4::kOutputs * r + k]);
    double p[kCameraParams], d_p[kCameraParams];
    corrections->CameraParams(sources.camera[r], p);
    const PreparedView& view = scene.views[sources.view[r]];
    CameraGradientOfRay(view.camera, view.world_from_cam, sources.pixel[2 * r], sources.pixel[2 * r + 1], scene.space,
                        p, g, d_p);
    corrections->AddGradient(sources.camera[r], d_p);
  }
}

}  // namespace nerf

#endif  // NERF_MODELS_FAST_CAMERA_GRADIENT_H_
