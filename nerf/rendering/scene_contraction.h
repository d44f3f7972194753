// Unbounded 360 scenes: the scene contraction of mip-NeRF 360 (Barron et al. 2022, eq. 10) and the
// ray parameter whose uniform steps are uniform in depth near the subject and in disparity beyond.
//
// Contraction, with the L-infinity norm (as nerfstudio's hash-grid models use it):
//   contract(x) = x                              if |x|_inf <= 1
//               = (2 - 1 / |x|_inf) x / |x|_inf  otherwise,
// so the unit cube around the subject is kept as it is and everything else, out to infinity, fills
// the shell up to |y|_inf < 2. With the max norm the contracted space is the cube [-2, 2]^3, which
// the hash grid and the occupancy grid fill completely; with the Euclidean norm of the paper it
// would be the ball of radius 2, leaving 48 % of the grid's cells outside it unused.
//
// Lattice parameter along a ray: s = u (the distance along the ray) up to u_inner, where the ray
// leaves the unit cube, then s = u_inner + c (u - u_inner) / (1 + u - u_inner), which tends to
// u_inner + c at infinity. For a ray leaving the cube through a face radially, 1 + (s - u_inner) / c
// is exactly the contracted radius of its point, so equal steps in s are equal steps in the
// contracted space the grids live in: dense where the subject is, spaced in disparity (1 /
// distance) beyond, and 1 / c times coarser there than inside (c = 1: as fine as inside).
#ifndef NERF_RENDERING_SCENE_CONTRACTION_H_
#define NERF_RENDERING_SCENE_CONTRACTION_H_

#include <algorithm>
#include <cmath>
#include <limits>

#include "nerf/core/kernels.h"

namespace nerf {

// contract(x) for a 3-vector (in -> out). The derivative (from Jets) is continuous at |x|_inf = 1.
struct ContractPoint {
  template <typename T>
  void operator()(const T* x, T* y) const {
    using std::abs;
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (std::abs(ValueOf(x[k])) > std::abs(ValueOf(x[axis]))) axis = k;
    }
    const T norm = abs(x[axis]);
    if (!(ValueOf(norm) > 1)) {  // inside (and NaN, which stays NaN below)
      for (int k = 0; k < 3; ++k) y[k] = x[k];
      return;
    }
    const T inverse = T(1) / norm;
    const T scale = (T(2) - inverse) * inverse;
    for (int k = 0; k < 3; ++k) y[k] = scale * x[k];
  }
};

// The distance u along a ray (in the units of its direction's length) of lattice parameter s, for a
// ray that leaves the unit cube at u = inner, with the outer range c = `outer`. Defined for
// s < inner + outer.
struct UnboundedRayDistance {
  double inner;
  double outer = 1.0;
  template <typename T>
  void operator()(const T* s, T* u) const {
    if (!(ValueOf(s[0]) > inner)) {
      u[0] = s[0];
      return;
    }
    const T q = (s[0] - T(inner)) / T(outer);  // in [0, 1)
    u[0] = T(inner) + q / (T(1) - q);
  }
};

// The inverse: lattice parameter s of the distance u.
inline double UnboundedRayParameter(double u, double inner, double outer = 1.0) {
  if (!(u > inner)) return u;
  const double beyond = u - inner;
  return inner + outer * beyond / (1 + beyond);
}

// Where a ray o + u d (|d| = 1) starting inside the cube [-1, 1]^3 leaves it; 0 for an origin
// outside the cube (the whole ray then counts as beyond it).
inline float UnitCubeExit(const float* origin, const float* unit_direction) {
  float exit = std::numeric_limits<float>::infinity();
  for (int k = 0; k < 3; ++k) {
    const float o = origin[k], d = unit_direction[k];
    if (!(o >= -1.0f && o <= 1.0f)) return 0.0f;
    if (std::abs(d) < 1e-12f) continue;
    exit = std::min(exit, ((d > 0 ? 1.0f : -1.0f) - o) / d);
  }
  return exit;
}

}  // namespace nerf

#endif  // NERF_RENDERING_SCENE_CONTRACTION_H_
