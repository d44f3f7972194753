// Tests of marching through a sparse occupancy grid: what a sparse march keeps, against the samples
// of a march through a full grid that fall in occupied cells (the reference).
#ifndef NERF_RENDERING_MARCH_TEST_HELPERS_H_
#define NERF_RENDERING_MARCH_TEST_HELPERS_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace nerf {

struct SparseMarchTally {
  int kept = 0, missed_at_boundaries = 0, reference_total = 0;
};

// One ray of trial `trial`: every sample the sparse march kept (t_sparse, n_sparse) is a reference
// sample (`expected`, sorted), and a reference sample may be missed only where float rounding puts
// it on a cell boundary: boundary_distance(t), in cells, under 1e-3.
template <typename BoundaryDistance>
void TallySparseMarch(const std::vector<float>& expected, const float* t_sparse, int n_sparse,
                      BoundaryDistance&& boundary_distance, int trial, SparseMarchTally* tally) {
  tally->reference_total += expected.size();
  for (int s = 0; s < n_sparse; ++s) {
    EXPECT_TRUE(std::binary_search(expected.begin(), expected.end(), t_sparse[s])) << trial << " " << s;
  }
  tally->kept += n_sparse;
  for (float t : expected) {
    if (std::binary_search(t_sparse, t_sparse + n_sparse, t)) continue;
    EXPECT_LT(boundary_distance(t), 1e-3f) << "trial " << trial << " t " << t;
    ++tally->missed_at_boundaries;
  }
}

// Over all rays: enough reference samples, at most one in a thousand missed, and nothing else.
inline void ExpectSparseMarchAgrees(const SparseMarchTally& tally) {
  EXPECT_GT(tally.reference_total, 1000);
  EXPECT_LE(tally.missed_at_boundaries, tally.reference_total / 1000);
  EXPECT_EQ(tally.kept + tally.missed_at_boundaries, tally.reference_total);
}

}  // namespace nerf

#endif  // NERF_RENDERING_MARCH_TEST_HELPERS_H_
