#include "nerf/occupancy_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace nerf {
namespace {

// EmptyBlockSize against its definition, checked cell by cell: the largest 2^k
// such that no cell of the aligned 2^k block around the cell is occupied (0 if
// the cell is). A resolution that is not a power of two gives partial blocks at
// the far faces.
TEST(OccupancyGrid, EmptyBlockSizeIsTheLargestEmptyAlignedBlock) {
  OccupancyGridConfig config;
  config.resolution = 40;
  const int r = config.resolution;
  OccupancyGrid grid(config, Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1), 0.01f);
  std::fill(grid.density().begin(), grid.density().end(), 0.0f);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> cell(0, r - 1);
  for (int k = 0; k < 6; ++k) grid.density()[(cell(rng) * r + cell(rng)) * r + cell(rng)] = 1e6f;
  grid.RefreshOccupancy();
  auto block_empty = [&](int x, int y, int z, int size) {
    const int x0 = x / size * size, y0 = y / size * size, z0 = z / size * size;
    for (int c = z0; c < std::min(r, z0 + size); ++c)
      for (int b = y0; b < std::min(r, y0 + size); ++b)
        for (int a = x0; a < std::min(r, x0 + size); ++a)
          if (grid.OccupiedCell(a, b, c)) return false;
    return true;
  };
  int large = 0;
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        int expected = 0;
        for (int size = 1; size < 2 * r && block_empty(x, y, z, size); size *= 2) expected = size;
        ASSERT_EQ(grid.EmptyBlockSize(x, y, z), expected) << x << " " << y << " " << z;
        large += expected >= 8;
      }
    }
  }
  EXPECT_GT(large, r * r * r / 4);
  // The whole grid is one empty block when nothing is occupied.
  std::fill(grid.density().begin(), grid.density().end(), 0.0f);
  grid.RefreshOccupancy();
  EXPECT_EQ(grid.EmptyBlockSize(3, 17, 39), 64);
}

// An update decays every cell and raises the visited ones (c % stride == phase) to the density
// found there: visited max(decay * old, new), the others decay * old.
TEST(OccupancyGrid, UpdateDecaysEveryCellAndRaisesTheVisitedOnes) {
  OccupancyGridConfig config;
  config.resolution = 16;
  config.decay = 0.5;
  OccupancyGrid grid(config, Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1), 0.01f);
  auto constant = [](float value) {
    return [value](const float*, size_t n, float* density) { std::fill(density, density + n, value); };
  };
  grid.Update(constant(8.0f), 1);  // every cell visited: the initial "unknown" becomes 8
  for (float d : grid.density()) ASSERT_EQ(d, 8.0f);
  const int stride = 8, phase = 3;
  grid.Update(constant(3.0f), 2, stride, phase);
  for (size_t c = 0; c < grid.density().size(); ++c) {
    ASSERT_EQ(grid.density()[c], 4.0f) << c;  // visited: max(0.5 * 8, 3); the others: 0.5 * 8
  }
  grid.Update(constant(3.0f), 3, stride, phase);
  for (size_t c = 0; c < grid.density().size(); ++c) {
    ASSERT_EQ(grid.density()[c], c % stride == phase ? 3.0f : 2.0f) << c;
  }
}

}  // namespace
}  // namespace nerf
