#include "nerf/rendering/scene_contraction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nerf/core/jet_eval.h"
#include "nerf/core/test_helpers.h"
#include "nerf/rendering/march_test_helpers.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {
namespace {

double MaxNorm(const double* y) { return std::max({std::abs(y[0]), std::abs(y[1]), std::abs(y[2])}); }

TEST(ContractPoint, KeepsTheUnitCubeAndMapsInfinityToRadiusTwo) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> inside(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    const double x[3] = {inside(rng), inside(rng), inside(rng)};
    double y[3];
    ContractPoint()(x, y);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(y[k], x[k]);  // exactly unchanged
  }
  // Known values: |x| = 2 along an axis lands at 1.5; a face point keeps its direction.
  const double on_axis[3] = {0.0, -2.0, 0.0};
  double y[3];
  ContractPoint()(on_axis, y);
  EXPECT_DOUBLE_EQ(y[1], -1.5);
  EXPECT_EQ(y[0], 0.0);
  const double oblique[3] = {4.0, 1.0, -2.0};  // |x|_inf = 4: scale (2 - 1/4) / 4
  ContractPoint()(oblique, y);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(y[k], oblique[k] * 1.75 / 4.0);
  // Towards infinity the max norm tends to 2 (1 / |x| away), and never reaches it.
  for (double distance : {10.0, 1e3, 1e6, 1e12}) {
    const double far[3] = {0.3 * distance, -distance, 0.5 * distance};
    ContractPoint()(far, y);
    EXPECT_NEAR(MaxNorm(y), 2.0 - 1.0 / distance, 1e-12 * distance) << distance;
    EXPECT_LT(MaxNorm(y), 2.0);
  }
  // Monotone along a ray from the centre.
  double previous = 0;
  for (double r = 0.1; r < 100; r *= 1.3) {
    const double x[3] = {0.2 * r, 0.9 * r, -0.4 * r};
    ContractPoint()(x, y);
    EXPECT_GT(MaxNorm(y), previous);
    previous = MaxNorm(y);
  }
}

TEST(ContractPoint, JetJacobianMatchesNumericDifferences) {
  ExpectJetMatchesNumericDiff<3, 3>(ContractPoint(), {0.3, -0.5, 0.8});   // inside: identity
  ExpectJetMatchesNumericDiff<3, 3>(ContractPoint(), {1.7, -0.5, 0.8});   // x face
  ExpectJetMatchesNumericDiff<3, 3>(ContractPoint(), {0.2, -6.0, 3.1});   // -y face
  ExpectJetMatchesNumericDiff<3, 3>(ContractPoint(), {40.0, 12.0, -95.0});  // far, -z face
}

TEST(ContractPoint, JacobianIsContinuousOnTheUnitCube) {
  // Just outside a face the Jacobian is the identity's limit (d scale / d |x| = 0 at |x| = 1).
  using Jet = ceres::Jet<double, 3>;
  const double point[3] = {1.0 + 1e-9, 0.4, -0.7};
  Jet x[3], y[3];
  for (int k = 0; k < 3; ++k) x[k] = Jet(point[k], k);
  ContractPoint()(x, y);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(y[r].v[c], r == c ? 1.0 : 0.0, 1e-8) << r << "," << c;
  }
}

TEST(UnboundedRayDistance, IsLinearInsideAndDisparityBeyond) {
  const double inner = 1.3;
  for (double s : {0.0, 0.5, 1.3}) {
    double u;
    UnboundedRayDistance{inner}(&s, &u);
    EXPECT_EQ(u, s);
  }
  // s = inner + q maps to u = inner + q / (1 - q): equal steps in s are equal steps in 1 / (1 + u - inner).
  for (double q : {0.25, 0.5, 0.9, 0.999}) {
    const double s = inner + q;
    double u;
    UnboundedRayDistance{inner}(&s, &u);
    EXPECT_NEAR(u, inner + q / (1 - q), 1e-12 * u);
    EXPECT_NEAR(1.0 / (1.0 + u - inner), 1 - q, 1e-12);
    EXPECT_NEAR(UnboundedRayParameter(u, inner), s, 1e-12);
  }
  // du/ds from Jets against central differences, inside and beyond the cube.
  for (double s : {0.7, 1.45, 1.9, 2.2}) {
    const double h = 1e-6;
    double u_plus, u_minus;
    const double s_plus = s + h, s_minus = s - h;
    UnboundedRayDistance{inner}(&s_plus, &u_plus);
    UnboundedRayDistance{inner}(&s_minus, &u_minus);
    const double numeric = (u_plus - u_minus) / (2 * h);
    EXPECT_NEAR(Derivative1(UnboundedRayDistance{inner}, s), numeric, 1e-6 * numeric) << s;
  }
  // du/ds is 1 up to the cube and grows as 1 / (1 - q)^2 beyond.
  EXPECT_NEAR(Derivative1(UnboundedRayDistance{inner}, inner + 0.5), 4.0, 1e-12);
}

TEST(UnboundedRayDistance, StepsInSAreStepsInContractedRadiusOnARadialRay) {
  // From the centre along +x: the ray leaves the unit cube at u = 1, and beyond it the contracted
  // radius of the point at s is s - inner + 1.
  const float origin[3] = {0, 0, 0}, direction[3] = {1, 0, 0};
  const double inner = UnitCubeExit(origin, direction);
  EXPECT_DOUBLE_EQ(inner, 1.0);
  for (double s = 1.05; s < 1.999; s += 0.1) {
    double u;
    UnboundedRayDistance{inner}(&s, &u);
    const double x[3] = {u, 0, 0};
    double y[3];
    ContractPoint()(x, y);
    EXPECT_NEAR(y[0], s - inner + 1, 1e-12) << s;
    // With the outer range c = 0.5 the same radius is reached at half the s beyond the cube: a
    // lattice twice as coarse there.
    const double s_half = inner + 0.5 * (s - inner);
    UnboundedRayDistance{inner, 0.5}(&s_half, &u);
    EXPECT_NEAR(u, x[0], 1e-9 * u) << s;
    EXPECT_NEAR(UnboundedRayParameter(u, inner, 0.5), s_half, 1e-12);
  }
  // Exits of rays from inside, and rays from outside count as beyond the cube from their origin.
  const float corner_ray[3] = {0.6f, 0.8f, 0.0f};
  EXPECT_NEAR(UnitCubeExit(origin, corner_ray), 1.25f, 1e-6f);
  const float outside[3] = {1.5f, 0, 0}, inward[3] = {-1, 0, 0};
  EXPECT_EQ(UnitCubeExit(outside, inward), 0.0f);
}

// A contracted lattice: every point's world length (delta) sums, between two distances, to the
// distance between them (the midpoint rule over du/ds), and an all-occupied grid keeps every point.
TEST(ContractedLattice, DeltasCoverTheRayAndTheLatticeIsUniformInS) {
  SamplingBox box;
  box.contracted = true;
  box.min = Eigen::Vector3f::Constant(-2);
  box.max = Eigen::Vector3f::Constant(2);
  box.step = 0.002f;
  OccupancyGridConfig config;
  config.resolution = 32;
  const OccupancyGrid all(config, box.min, box.max, box.step);
  Ray<float> ray;
  const float o[3] = {0.3f, -0.2f, 0.1f}, d[3] = {0.8f, 0.5f, -0.4f};  // not unit length
  for (int k = 0; k < 3; ++k) ray.origin[k] = o[k], ray.direction[k] = d[k], ray.viewdir[k] = d[k];
  ray.near = 0.05f;
  ray.far = std::numeric_limits<float>::infinity();
  RayLattice lattice;
  ASSERT_TRUE(MakeRayLattice(ray, box, 0.5f, &lattice));
  const float norm = DirectionNorm(ray);
  const int expected = static_cast<int>(std::ceil((lattice.end - lattice.first) / box.step));
  std::vector<float> t(4096), delta(4096);
  const int n = MarchRay(ray, 0.5f, box, all, 4096, t.data(), delta.data());
  EXPECT_EQ(n, expected);
  // Lattice parameters are uniform in s, and s(t) recovers them.
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(lattice.LatticeDistance(t[i]), lattice.Parameter(i), 2e-5f * (1 + lattice.Parameter(i))) << i;
  }
  // World length from the near point to the point at distance 3 (beyond the cube) is covered by
  // the deltas of the samples before it.
  double covered = 0;
  int i = 0;
  const float u_stop = 3.0f;
  for (; i < n && t[i] * norm < u_stop; ++i) covered += delta[i];
  const double u_first = t[0] * norm - 0.5 * delta[0];  // the first sample's interval starts half a delta before it
  const double u_last = t[i - 1] * norm + 0.5 * delta[i - 1];
  EXPECT_NEAR(covered, u_last - u_first, 1e-3 * (u_last - u_first));
  EXPECT_GT(u_last, 2.9);
  // All positions lie inside the grid's cube.
  for (int k = 0; k < n; ++k) {
    float unit[3];
    SamplePosition(ray, t[k], box, unit);
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(unit[a], 0.0f);
      EXPECT_LT(unit[a], 1.0f);
    }
  }
}

// As MarchRay.KeepsExactlyTheLatticePointsInOccupiedCells, in a contracted space: occupied blobs
// inside the unit cube and beyond it; the kept samples are exactly the lattice points whose
// contracted position falls in an occupied cell.
TEST(ContractedLattice, KeepsExactlyTheLatticePointsInOccupiedCells) {
  SamplingBox box;
  box.contracted = true;
  box.min = Eigen::Vector3f::Constant(-2);
  box.max = Eigen::Vector3f::Constant(2);
  box.step = 0.004f;
  OccupancyGridConfig config;
  config.resolution = 64;
  OccupancyGrid all(config, box.min, box.max, box.step);
  OccupancyGrid sparse(config, box.min, box.max, box.step);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> cell(0, 63), radius(0, 4);
  std::fill(sparse.density().begin(), sparse.density().end(), 0.0f);
  for (int blob = 0; blob < 40; ++blob) {
    const int cx = cell(rng), cy = cell(rng), cz = cell(rng), r = radius(rng);
    for (int z = std::max(0, cz - r); z <= std::min(63, cz + r); ++z)
      for (int y = std::max(0, cy - r); y <= std::min(63, cy + r); ++y)
        for (int x = std::max(0, cx - r); x <= std::min(63, cx + r); ++x) sparse.density()[(z * 64 + y) * 64 + x] = 1e6f;
  }
  sparse.RefreshOccupancy();
  ASSERT_LT(sparse.OccupiedFraction(), 0.2);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  SparseMarchTally tally;
  for (int trial = 0; trial < 200; ++trial) {
    Ray<float> ray;
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = 0.9f * uniform(rng);
      ray.direction[k] = uniform(rng);
      ray.viewdir[k] = ray.direction[k];
    }
    ray.near = 0.0f;
    ray.far = std::numeric_limits<float>::infinity();
    const float jitter = 0.5f * (uniform(rng) + 1.0f);
    std::vector<float> t_all(8192), t_sparse(8192);
    const int n_all = MarchRay(ray, jitter, box, all, 8192, t_all.data());
    const int n_sparse = MarchRay(ray, jitter, box, sparse, 8192, t_sparse.data());
    std::vector<float> expected;
    std::vector<float> boundary_distance;
    for (int s = 0; s < n_all; ++s) {
      float unit[3];
      SamplePosition(ray, t_all[s], box, unit);
      const int c[3] = {static_cast<int>(unit[0] * 64), static_cast<int>(unit[1] * 64), static_cast<int>(unit[2] * 64)};
      if (sparse.OccupiedCell(c[0], c[1], c[2])) expected.push_back(t_all[s]);
    }
    TallySparseMarch(
        expected, t_sparse.data(), n_sparse,
        [&](float t) {
          float unit[3];
          SamplePosition(ray, t, box, unit);
          float nearest = 1;
          for (int k = 0; k < 3; ++k) nearest = std::min(nearest, std::abs(unit[k] * 64 - std::round(unit[k] * 64)));
          return nearest;
        },
        trial, &tally);
  }
  ExpectSparseMarchAgrees(tally);
}

}  // namespace
}  // namespace nerf
