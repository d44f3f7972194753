#include "nerf/rendering/ray_marching.h"

#include <algorithm>
#include <cmath>

namespace nerf {
namespace {

// [t0, t1] of the ray inside the box and between its near and far; false if empty.
bool RayBoxRange(const Ray<float>& ray, const SamplingBox& box, float* t0, float* t1) {
  float lo = ray.near, hi = ray.far;
  for (int k = 0; k < 3; ++k) {
    const float o = ray.origin[k], d = ray.direction[k];
    if (std::abs(d) < 1e-12f) {
      if (o < box.min[k] || o > box.max[k]) return false;
      continue;
    }
    float a = (box.min[k] - o) / d, b = (box.max[k] - o) / d;
    if (a > b) std::swap(a, b);
    lo = std::max(lo, a);
    hi = std::min(hi, b);
  }
  *t0 = lo;
  *t1 = hi;
  return lo < hi;
}

// The point at t on the ray, with explicit fused multiply-adds: the straight part of MarchSegment
// is written so that no compiler contraction can change it, as MarchSegments computes the same.
void MarchPoint(const Ray<float>& ray, float t, float* x) {
  for (int k = 0; k < 3; ++k) x[k] = std::fma(t, ray.direction[k], ray.origin[k]);
}

// Cell of a grid point given in the box's coordinates; false outside the grid.
bool CellOf(const float* point, const SamplingBox& box, int res, int* cell) {
  bool inside = true;
  for (int k = 0; k < 3; ++k) {
    const float unit = (point[k] - box.min[k]) / (box.max[k] - box.min[k]);
    cell[k] = static_cast<int>(unit * res);
    inside = inside && cell[k] >= 0 && cell[k] < res;
  }
  return inside;
}

}  // namespace

bool MakeRayLattice(const Ray<float>& ray, const SamplingBox& box, float jitter, RayLattice* lattice) {
  const float norm = DirectionNorm(ray);
  lattice->contracted = box.contracted;
  lattice->box_step = box.step;
  if (!box.contracted) {
    float t0, t1;
    if (!RayBoxRange(ray, box, &t0, &t1)) return false;
    lattice->step = box.step / norm;
    lattice->first = t0 + jitter * lattice->step;
    lattice->end = t1;
    return true;
  }
  // Contracted: every point of the ray lies in the grid's cube; the lattice runs from the near
  // distance to infinity (s = inner + outer) or the far distance.
  const float unit_direction[3] = {ray.direction[0] / norm, ray.direction[1] / norm, ray.direction[2] / norm};
  lattice->inner = UnitCubeExit(ray.origin, unit_direction);
  lattice->outer = box.outer_range;
  lattice->inv_norm = 1.0f / norm;
  lattice->step = box.step;
  const float infinity = lattice->inner + lattice->outer;
  const float s_near =
      static_cast<float>(UnboundedRayParameter(std::max(0.0f, ray.near) * norm, lattice->inner, lattice->outer));
  const float s_far = std::isfinite(ray.far)
                          ? static_cast<float>(UnboundedRayParameter(ray.far * norm, lattice->inner, lattice->outer))
                          : infinity;
  lattice->first = s_near + jitter * box.step;
  lattice->end = std::min(s_far, infinity);
  return lattice->first < lattice->end;
}

int MarchSegment(const Ray<float>& ray, const RayLattice& lattice, int* index, const SamplingBox& box,
                 const OccupancyGrid& grid, int max_samples, float* params_out) {
  const Eigen::Vector3f extent = box.max - box.min;
  const int res = grid.config().resolution;
  // The ray in cell units (cell = origin_cells + t direction_cells), for the exits of empty blocks.
  // Straight lines stay straight in cell space in a box, and inside the unit cube of a contracted
  // space (where the contraction is the identity).
  float origin_cells[3], inv_direction_cells[3];
  bool moves[3];
  for (int k = 0; k < 3; ++k) {
    origin_cells[k] = (ray.origin[k] - box.min[k]) / extent[k] * res;
    moves[k] = std::abs(ray.direction[k]) >= 1e-12f;
    inv_direction_cells[k] = moves[k] ? extent[k] / (ray.direction[k] * res) : 0.0f;
  }
  const float inv_step = 1.0f / lattice.step;
  const float cells_per_contracted_unit = 0.25f * res;  // contracted: the grid spans [-2, 2]
  // Parameter per unit of t: the box lattice is in t, the contracted one in s = t |d| inside.
  const float param_per_t = lattice.contracted ? 1.0f / lattice.inv_norm : 1.0f;
  const float straight_end = lattice.contracted ? lattice.inner : lattice.end;
  int n = 0, i = *index;
  while (n < max_samples) {
    const float param = lattice.Parameter(i);
    if (!(param < lattice.end)) break;
    int cell[3];
    if (param > straight_end) {
      // Beyond the unit cube of a contracted space: each point's cell, one by one.
      const float t = lattice.T(param);
      float x[3];
      PointOnRay(ray, t, x);
      float y[3];
      ContractPoint()(x, y);
      // The grid spans the contracted cube [-2, 2]^3: (y + 2) (res / 4) is exactly CellOf's
      // (y - min) / extent * res (the factors are powers of two), without its divisions.
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        cell[k] = static_cast<int>((y[k] + 2.0f) * cells_per_contracted_unit);
        inside = inside && cell[k] >= 0 && cell[k] < res;
      }
      if (inside && grid.OccupiedCell(cell[0], cell[1], cell[2])) {
        if (params_out) params_out[n] = param;
        ++n;
      }
      ++i;
      continue;
    }
    const float t = lattice.contracted ? param * lattice.inv_norm : param;
    float x[3];
    MarchPoint(ray, t, x);
    // Rounding can put the first or last lattice point just outside the box: step over it.
    const int size = CellOf(x, box, res, cell) ? grid.EmptyBlockSize(cell[0], cell[1], cell[2]) : -1;
    if (size == 0) {
      if (params_out) params_out[n] = param;
      ++n;
      ++i;
      continue;
    }
    if (size < 0) {
      ++i;
      continue;
    }
    // Empty: jump to the first lattice point past the block's exit (not past the straight part).
    // The 1e-3 step of slack makes the jump land on, never past, a point that rounding puts on the
    // exit plane.
    float t_exit = straight_end / param_per_t;
    for (int k = 0; k < 3; ++k) {
      if (!moves[k]) continue;
      const int first = cell[k] & ~(size - 1);
      const float plane = static_cast<float>(inv_direction_cells[k] > 0 ? first + size : first);
      t_exit = std::min(t_exit, (plane - origin_cells[k]) * inv_direction_cells[k]);
    }
    i += std::max(1, static_cast<int>(std::ceil(std::fma(std::fma(t_exit, param_per_t, -param), inv_step, -1e-3f))));
  }
  *index = i;
  return n;
}

int MarchRay(const Ray<float>& ray, float jitter, const SamplingBox& box, const OccupancyGrid& grid,
             int max_samples, float* t_out, float* delta_out) {
  RayLattice lattice;
  if (!MakeRayLattice(ray, box, jitter, &lattice)) return 0;
  int index = 0;
  const int n = MarchSegment(ray, lattice, &index, box, grid, max_samples, t_out);
  for (int s = 0; s < n && t_out; ++s) {
    if (delta_out) delta_out[s] = lattice.Delta(t_out[s]);
    t_out[s] = lattice.T(t_out[s]);
  }
  return n;
}

}  // namespace nerf
