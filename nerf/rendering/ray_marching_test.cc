#include "nerf/rendering/ray_marching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace nerf {
namespace {

// A res^3 grid over `box` with occupied blobs of a few cells (and all else empty).
OccupancyGrid BlobGrid(const SamplingBox& box, int res, int blobs, std::mt19937* rng) {
  OccupancyGridConfig config;
  config.resolution = res;
  OccupancyGrid grid(config, box.min, box.max, box.step);
  std::fill(grid.density().begin(), grid.density().end(), 0.0f);
  std::uniform_int_distribution<int> cell(0, res - 1), radius(0, 3);
  for (int blob = 0; blob < blobs; ++blob) {
    const int cx = cell(*rng), cy = cell(*rng), cz = cell(*rng), r = radius(*rng);
    for (int z = std::max(0, cz - r); z <= std::min(res - 1, cz + r); ++z)
      for (int y = std::max(0, cy - r); y <= std::min(res - 1, cy + r); ++y)
        for (int x = std::max(0, cx - r); x <= std::min(res - 1, cx + r); ++x)
          grid.density()[(static_cast<size_t>(z) * res + y) * res + x] = 1e6f;
  }
  grid.RefreshOccupancy();
  return grid;
}

// Rays from inside and around the box in random directions; every fifth has a zero direction
// component (which the block exits skip).
std::vector<Ray<float>> RandomRays(int n, float origin_scale, float far, std::mt19937* rng) {
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  std::vector<Ray<float>> rays(n);
  for (int r = 0; r < n; ++r) {
    for (int k = 0; k < 3; ++k) {
      rays[r].origin[k] = origin_scale * uniform(*rng);
      rays[r].direction[k] = uniform(*rng);
    }
    if (r % 5 == 0) rays[r].direction[r % 3] = 0.0f;
    for (int k = 0; k < 3; ++k) rays[r].viewdir[k] = rays[r].direction[k];
    rays[r].near = 0.0f;
    rays[r].far = far;
  }
  return rays;
}

// MarchSegments against MarchSegment on each ray, wave after wave of at most max_samples per ray
// (as rendering marches) until every ray is done: the same samples, counts and indices, bit for bit,
// and without an output the same counts and indices.
void ExpectBatchMarchEqualsOneByOne(const SamplingBox& box, const OccupancyGrid& grid,
                                    const std::vector<Ray<float>>& rays, int max_samples, std::mt19937* rng) {
  std::uniform_real_distribution<float> jitter(0.0f, 1.0f);
  std::vector<RayLattice> lattices;
  std::vector<Ray<float>> kept_rays;
  for (const Ray<float>& ray : rays) {
    RayLattice lattice;
    if (!MakeRayLattice(ray, box, jitter(*rng), &lattice)) continue;
    lattices.push_back(lattice);
    kept_rays.push_back(ray);
  }
  ASSERT_GT(kept_rays.size(), 100u);
  // The live rays, in a shuffled order of slots.
  std::vector<int> live(kept_rays.size());
  std::iota(live.begin(), live.end(), 0);
  std::shuffle(live.begin(), live.end(), *rng);
  std::vector<int> batch_indices(kept_rays.size(), 0), single_indices(kept_rays.size(), 0);
  int waves = 0;
  size_t total = 0;
  while (!live.empty()) {
    const int n = static_cast<int>(live.size());
    std::vector<float> batch_params(static_cast<size_t>(n) * max_samples, -1.0f), single_params = batch_params;
    std::vector<int> batch_counts(n, -1), single_counts(n, -1), counts_only(n, -1);
    // Without an output, the same counts and indices.
    std::vector<int> counting_indices = batch_indices;
    MarchSegments(kept_rays.data(), lattices.data(), live.data(), n, counting_indices.data(), box, grid, max_samples,
                  nullptr, counts_only.data());
    MarchSegments(kept_rays.data(), lattices.data(), live.data(), n, batch_indices.data(), box, grid, max_samples,
                  batch_params.data(), batch_counts.data());
    std::vector<int> still_live;
    for (int a = 0; a < n; ++a) {
      const int k = live[a];
      single_counts[a] = MarchSegment(kept_rays[k], lattices[k], &single_indices[k], box, grid, max_samples,
                                      single_params.data() + static_cast<size_t>(a) * max_samples);
      ASSERT_EQ(batch_counts[a], single_counts[a]) << "wave " << waves << " ray " << k;
      ASSERT_EQ(batch_indices[k], single_indices[k]) << "wave " << waves << " ray " << k;
      ASSERT_EQ(counts_only[a], single_counts[a]) << "wave " << waves << " ray " << k;
      ASSERT_EQ(counting_indices[k], single_indices[k]) << "wave " << waves << " ray " << k;
      for (int s = 0; s < single_counts[a]; ++s) {
        const size_t at = static_cast<size_t>(a) * max_samples + s;
        ASSERT_EQ(batch_params[at], single_params[at]) << "wave " << waves << " ray " << k << " sample " << s;
      }
      total += single_counts[a];
      if (single_counts[a] == max_samples) still_live.push_back(k);
    }
    live = still_live;
    ++waves;
  }
  EXPECT_GT(total, 1000u);
}

TEST(MarchSegments, EqualsMarchSegmentRayByRayInABox) {
  std::mt19937 rng(11);
  SamplingBox box;
  box.min = Eigen::Vector3f(-1.0f, -0.8f, -1.2f);
  box.max = Eigen::Vector3f(1.0f, 0.9f, 1.1f);
  box.step = 0.004f;
  for (int res : {64, 37}) {
    const OccupancyGrid grid = BlobGrid(box, res, res * res * res / 2500, &rng);
    ASSERT_LT(grid.OccupiedFraction(), 0.2);
    const std::vector<Ray<float>> rays = RandomRays(400, 1.6f, 10.0f, &rng);
    for (int max_samples : {1, 3, 64, 4096}) {
      SCOPED_TRACE(testing::Message() << "resolution " << res << ", max_samples " << max_samples);
      ExpectBatchMarchEqualsOneByOne(box, grid, rays, max_samples, &rng);
    }
  }
}

TEST(MarchSegments, EqualsMarchSegmentRayByRayInAContractedSpace) {
  std::mt19937 rng(12);
  SamplingBox box;
  box.contracted = true;
  box.min = Eigen::Vector3f::Constant(-2);
  box.max = Eigen::Vector3f::Constant(2);
  box.step = 0.004f;
  const OccupancyGrid grid = BlobGrid(box, 64, 60, &rng);
  const std::vector<Ray<float>> rays = RandomRays(300, 0.9f, std::numeric_limits<float>::infinity(), &rng);
  for (int max_samples : {2, 64, 8192}) {
    SCOPED_TRACE(testing::Message() << "max_samples " << max_samples);
    ExpectBatchMarchEqualsOneByOne(box, grid, rays, max_samples, &rng);
  }
}

}  // namespace
}  // namespace nerf
