// Where the fast model's samples lie along a ray: a fixed lattice of points per ray, kept where the
// occupancy grid is occupied, in one of two sample spaces:
//
//   box:        a box in ray space (world coordinates for pinhole rays, NDC coordinates for NDC
//               rays); lattice points t = t_first + i dt, dt = box.step / |d|, each standing for a
//               ray-space length box.step.
//   contracted: unbounded 360 scenes; the grids cover the contracted cube [-2, 2]^3 (see
//               nerf/rendering/scene_contraction.h) and the lattice is uniform in the ray parameter s
//               (depth inside the unit cube, disparity beyond), s_i = s_first + i box.step; a
//               point stands for the world length box.step * du/ds.
//
// Lattice points are computed from their index, never accumulated, so skipping empty space can
// never move a kept sample (the tests compare bit for bit).
#ifndef NERF_RENDERING_RAY_MARCHING_H_
#define NERF_RENDERING_RAY_MARCHING_H_

#include <Eigen/Core>
#include <cmath>

#include "nerf/cameras/rays.h"
#include "nerf/core/jet_eval.h"
#include "nerf/rendering/occupancy_grid.h"
#include "nerf/rendering/scene_contraction.h"

namespace nerf {

// The box the grids cover: in ray space, or in contracted space ([-2, 2]^3) when `contracted`.
struct SamplingBox {
  Eigen::Vector3f min = Eigen::Vector3f::Constant(-1), max = Eigen::Vector3f::Constant(1);
  float step = 0.01f;  // lattice spacing: ray-space distance (box) or s-distance (contracted)
  bool contracted = false;
  // Contracted: the range of s beyond the unit cube (nerf/rendering/scene_contraction.h); the lattice there
  // is 1 / outer_range times coarser in contracted space than inside.
  float outer_range = 1.0f;
};

// One ray's lattice.
struct RayLattice {
  float first = 0;  // parameter of lattice point 0 (box: t; contracted: s)
  float step = 0;   // between lattice points, in the same parameter
  float end = 0;    // points at parameters >= end are not on the ray's lattice
  // Contracted only: s (= distance u, for |d| = 1) where the ray leaves the unit cube, and 1 / |d|.
  float inner = 0;
  float outer = 1;
  float inv_norm = 1;
  bool contracted = false;
  float box_step = 0;  // box: the ray-space length each point stands for

  // One fused multiply-add in every translation unit (the vectorised marcher computes the same).
  float Parameter(int index) const { return std::fma(static_cast<float>(index), step, first); }
  // The ray parameter t of lattice parameter p.
  float T(float p) const {
    if (!contracted) return p;
    float u;
    UnboundedRayDistance{inner, outer}(&p, &u);
    return u * inv_norm;
  }
  // The ray-space (box) or world (contracted) length that the sample at parameter p stands for.
  float Delta(float p) const {
    if (!contracted) return box_step;
    return step * Derivative1(UnboundedRayDistance{inner, outer}, p);
  }
  // The distance along the ray in which the lattice is uniform, at ray parameter t: ray-space
  // distance t |d| in a box, s in a contracted space (what the distortion loss measures).
  float LatticeDistance(float t) const {
    if (!contracted) return t * box_step / step;
    return static_cast<float>(UnboundedRayParameter(t / inv_norm, inner, outer));
  }
};

// The lattice of `ray` between its near and far inside `box`, shifted by jitter in [0, 1) steps;
// false when the ray misses the box.
bool MakeRayLattice(const Ray<float>& ray, const SamplingBox& box, float jitter, RayLattice* lattice);

// Marches lattice points *index, *index + 1, ... of `lattice` while their parameter is below its end,
// writing the parameters of those in occupied cells (at most max_samples) to params_out (if not
// null) and advancing *index. Returns the count.
int MarchSegment(const Ray<float>& ray, const RayLattice& lattice, int* index, const SamplingBox& box,
                 const OccupancyGrid& grid, int max_samples, float* params_out);

// MarchSegment on many rays at once: for each a in [0, n), with k = slots[a], exactly
//   counts[a] = MarchSegment(rays[k], lattices[k], &indices[k], box, grid, max_samples,
//                            params_out + a * max_samples)
// (params_out null: only the counts and indices).
// With AVX-512, 16 rays march side by side, a finished ray's lane taking the next ray, so the
// jumps' lookups and arithmetic, a long chain of dependent steps for one ray, overlap across rays
// (ray_marching_batch.cc). Points beyond the unit cube of a contracted space are left to MarchSegment.
void MarchSegments(const Ray<float>* rays, const RayLattice* lattices, const int* slots, int n, int* indices,
                   const SamplingBox& box, const OccupancyGrid& grid, int max_samples, float* params_out,
                   int* counts);

// The samples of one whole ray (MakeRayLattice then MarchSegment from index 0): their ray
// parameters t (and, if not null, the lengths they stand for). Returns the count.
int MarchRay(const Ray<float>& ray, float jitter, const SamplingBox& box, const OccupancyGrid& grid,
             int max_samples, float* t_out, float* delta_out = nullptr);

// The grid coordinates in [0, 1]^3 of the point at ray parameter t: the hash grid's and the
// occupancy grid's input.
inline void SamplePosition(const Ray<float>& ray, float t, const SamplingBox& box, float* unit) {
  float p[3];
  PointOnRay(ray, t, p);
  if (box.contracted) {
    const float x[3] = {p[0], p[1], p[2]};
    ContractPoint()(x, p);
  }
  for (int k = 0; k < 3; ++k) unit[k] = (p[k] - box.min[k]) / (box.max[k] - box.min[k]);
}

inline float DirectionNorm(const Ray<float>& ray) {
  return std::sqrt(ray.direction[0] * ray.direction[0] + ray.direction[1] * ray.direction[1] +
                   ray.direction[2] * ray.direction[2]);
}

}  // namespace nerf

#endif  // NERF_RENDERING_RAY_MARCHING_H_
