#include "nerf/rendering/occupancy_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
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

// An update decays every cell and raises the visited ones - those with c % stride == phase and the
// occupied ones (decay 0.5 could take any of them below the threshold within a stride) - to the
// density found there: visited max(decay * old, new), the others decay * old.
TEST(OccupancyGrid, UpdateDecaysEveryCellAndRaisesTheVisitedOnes) {
  OccupancyGridConfig config;
  config.resolution = 16;
  config.decay = 0.5;
  OccupancyGrid grid(config, Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1), 0.01f);
  auto constant = [](float value) {
    return [value](const float*, size_t n, float* density) { std::fill(density, density + n, value); };
  };
  // Every cell visited: the initial "unknown" becomes 8 in the half x < 0.5, 0 elsewhere.
  grid.Update([](const float* p, size_t n, float* density) {
                for (size_t k = 0; k < n; ++k) density[k] = p[3 * k] < 0.5f ? 8.0f : 0.0f;
              },
              1);
  auto x_of = [](size_t c) { return c % 16; };
  for (size_t c = 0; c < grid.density().size(); ++c) ASSERT_EQ(grid.density()[c], x_of(c) < 8 ? 8.0f : 0.0f);
  ASSERT_EQ(grid.OccupiedFraction(), 0.5);
  const int stride = 8;
  grid.Update(constant(3.0f), 2, stride, 3);
  for (size_t c = 0; c < grid.density().size(); ++c) {
    // Occupied: max(0.5 * 8, 3); this phase's empty cells: max(0.5 * 0, 3); the others: 0.5 * 0.
    const float expected = x_of(c) < 8 ? 4.0f : (c % stride == 3 ? 3.0f : 0.0f);
    ASSERT_EQ(grid.density()[c], expected) << c;
  }
  grid.Update(constant(1.0f), 3, stride, 4);
  for (size_t c = 0; c < grid.density().size(); ++c) {
    // Occupied: max(0.5 * 4, 1) and max(0.5 * 3, 1); this phase's empty cells max(0, 1); others 0.
    const float expected = x_of(c) < 8 ? 2.0f : (c % stride == 3 ? 1.5f : (c % stride == 4 ? 1.0f : 0.0f));
    ASSERT_EQ(grid.density()[c], expected) << c;
  }
}

// An occupied cell is tested again at each update only while `stride` decays could take it below its
// threshold (-log(0.99) / 0.01 = 1.005 here) before its phase comes round; a cell far above it keeps
// decaying untested, and stays occupied until then.
TEST(OccupancyGrid, UpdateTestsOnlyTheOccupiedCellsThatCouldLeaveBeforeTheirPhase) {
  OccupancyGridConfig config;
  config.resolution = 16;
  config.decay = 0.9;
  const int stride = 8, phase = 2;  // 0.9^8 = 0.43: a cell stays above 1.005 for a whole stride from 2.33 up
  OccupancyGrid grid(config, Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1), 0.01f);
  auto x_of = [](size_t c) { return static_cast<int>(c % 16); };  // c % 8 is x % 8: phase 2 is x = 2 and 10
  // x < 4: far above the threshold (100); 4 <= x < 8: just above it (2); the rest empty (0).
  for (size_t c = 0; c < grid.density().size(); ++c) {
    grid.density()[c] = x_of(c) < 4 ? 100.0f : x_of(c) < 8 ? 2.0f : 0.0f;
  }
  grid.density()[0] = std::numeric_limits<float>::max();  // never tested
  grid.RefreshOccupancy();
  grid.Update([](const float*, size_t n, float* density) { std::fill(density, density + n, 500.0f); }, 4, stride,
              phase);
  for (size_t c = 0; c < grid.density().size(); ++c) {
    const int x = x_of(c);
    float expected = 0.0f;  // empty and not this phase's: 0 decayed
    if (c == 0 || x % stride == phase || (x >= 4 && x < 8)) {
      expected = 500.0f;  // tested: never before, this phase's, or 2 * 0.43 below 1.005
    } else if (x < 4) {
      expected = 100.0f * static_cast<float>(config.decay);  // far above: decayed, untested
    }
    ASSERT_EQ(grid.density()[c], expected) << c;
  }
  EXPECT_EQ(grid.OccupiedFraction(), 9.0 / 16);  // x < 8 and x = 10
}

// A ball of density seen by a coarse grid whose cells touching it are occupied, all but one: the
// refinement keeps the fine cells wholly inside the ball, empties those it misses and every fine
// cell of an empty coarse cell, and may go either way only on the ball's surface.
TEST(OccupancyGrid, RefinedKeepsTheFineCellsTheDensityFillsAndNoOthers) {
  OccupancyGridConfig config;
  config.resolution = 8;
  const int r = config.resolution, factor = 4, fr = r * factor;
  OccupancyGrid coarse(config, Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1), 0.01f);
  const Eigen::Vector3f centre(0.43f, 0.52f, 0.61f);
  const float radius = 0.23f;
  auto ball = [&](const float* p, size_t n, float* density) {
    for (size_t k = 0; k < n; ++k) {
      density[k] = (Eigen::Map<const Eigen::Vector3f>(p + 3 * k) - centre).norm() < radius ? 1e3f : 0.0f;
    }
  };
  // Nearest and farthest distance from the ball's centre to the cell [x, x + 1]^3 / res.
  auto distances = [&](int x, int y, int z, int res) {
    const Eigen::Vector3f lo = Eigen::Vector3f(x, y, z) / res;
    const Eigen::Vector3f hi = lo + Eigen::Vector3f::Constant(1.0f / res);
    const Eigen::Vector3f nearest = centre.cwiseMax(lo).cwiseMin(hi);
    Eigen::Vector3f farthest;
    for (int k = 0; k < 3; ++k) farthest[k] = std::abs(centre[k] - lo[k]) > std::abs(centre[k] - hi[k]) ? lo[k] : hi[k];
    return std::make_pair((nearest - centre).norm(), (farthest - centre).norm());
  };
  const int left_empty = (4 * r + 3) * r + 3;  // cell (3, 3, 4) touches the ball
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        const int c = (z * r + y) * r + x;
        coarse.density()[c] = distances(x, y, z, r).first < radius && c != left_empty ? 1e6f : 0.0f;
      }
    }
  }
  coarse.RefreshOccupancy();
  ASSERT_FALSE(coarse.OccupiedCell(3, 3, 4));
  const OccupancyGrid fine = coarse.Refined(factor, 3, ball, 7);
  ASSERT_EQ(fine.config().resolution, fr);
  int inside = 0, outside = 0, of_empty_parent = 0;
  for (int z = 0; z < fr; ++z) {
    for (int y = 0; y < fr; ++y) {
      for (int x = 0; x < fr; ++x) {
        const auto [nearest, farthest] = distances(x, y, z, fr);
        if (!coarse.OccupiedCell(x / factor, y / factor, z / factor)) {
          ASSERT_FALSE(fine.OccupiedCell(x, y, z)) << x << " " << y << " " << z;
          of_empty_parent += nearest < radius;
        } else if (farthest < radius) {
          ASSERT_TRUE(fine.OccupiedCell(x, y, z)) << x << " " << y << " " << z;
          ++inside;
        } else if (nearest > radius) {
          ASSERT_FALSE(fine.OccupiedCell(x, y, z)) << x << " " << y << " " << z;
          ++outside;
        }
      }
    }
  }
  EXPECT_GT(inside, 500);
  EXPECT_GT(outside, 1000);
  EXPECT_GT(of_empty_parent, 10);  // the coarse cell left empty held some of the ball
  EXPECT_LT(fine.OccupiedFraction(), 0.6 * coarse.OccupiedFraction());
}

// A grid rebuilt from its packed cells marches the same: every cell's occupancy and empty block, at a
// resolution whose cell count is not a multiple of 8 (a partial last byte).
TEST(OccupancyGrid, FromPackedOccupancyRestoresEveryCellAndEmptyBlock) {
  OccupancyGridConfig config;
  config.resolution = 37;
  const int r = config.resolution;
  const Eigen::Vector3f box_min = Eigen::Vector3f::Constant(-1), box_max = Eigen::Vector3f::Constant(1);
  OccupancyGrid grid(config, box_min, box_max, 0.01f);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (float& d : grid.density()) d = uniform(rng) < 0.02f ? 1e6f : 0.0f;
  grid.RefreshOccupancy();
  const std::vector<uint8_t> packed = grid.PackedOccupancy();
  ASSERT_EQ(packed.size(), (static_cast<size_t>(r) * r * r + 7) / 8);
  const OccupancyGrid back = OccupancyGrid::FromPackedOccupancy(config, box_min, box_max, packed);
  int occupied = 0;
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        ASSERT_EQ(back.OccupiedCell(x, y, z), grid.OccupiedCell(x, y, z)) << x << " " << y << " " << z;
        ASSERT_EQ(back.EmptyBlockSize(x, y, z), grid.EmptyBlockSize(x, y, z)) << x << " " << y << " " << z;
        occupied += grid.OccupiedCell(x, y, z);
      }
    }
  }
  EXPECT_GT(occupied, 500);
  EXPECT_EQ(back.OccupiedFraction(), grid.OccupiedFraction());
  std::vector<uint8_t> short_by_one(packed.begin(), packed.end() - 1);
  EXPECT_THROW(OccupancyGrid::FromPackedOccupancy(config, box_min, box_max, short_by_one), std::invalid_argument);
}

}  // namespace
}  // namespace nerf
