// The fast model's rendering grid on its own: when it bakes, what it hands rendering, and its trip
// through the checkpoint's render cache.
#include "nerf/models/fast/baked_render_grid.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "util/error.h"

namespace nerf {
namespace {

const Eigen::Vector3f kMin = Eigen::Vector3f::Constant(-1), kMax = Eigen::Vector3f::Constant(1);

// A training grid of 8^3 cells with the cells of a ball of radius 0.3 about the box's centre
// occupied, and that ball's density.
OccupancyGrid BallGrid() {
  OccupancyGridConfig config;
  config.resolution = 8;
  OccupancyGrid grid(config, kMin, kMax, 0.01f);
  const int r = config.resolution;
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        const Eigen::Vector3f centre = (Eigen::Vector3f(x, y, z) + Eigen::Vector3f::Constant(0.5f)) / r;
        grid.density()[(z * r + y) * r + x] = (centre - Eigen::Vector3f::Constant(0.5f)).norm() < 0.3f ? 1e6f : 0.0f;
      }
    }
  }
  grid.RefreshOccupancy();
  return grid;
}

void BallDensity(const float* unit, size_t n, float* density) {
  for (size_t k = 0; k < n; ++k) {
    density[k] =
        (Eigen::Map<const Eigen::Vector3f>(unit + 3 * k) - Eigen::Vector3f::Constant(0.5f)).norm() < 0.3f ? 1e3f : 0.0f;
  }
}

TEST(BakedRenderGrid, BakesOnceWithinItsBudgetAndUntilDropped) {
  const OccupancyGrid training = BallGrid();
  const double occupied_cells = training.OccupiedFraction() * 512;
  ASSERT_GT(occupied_cells, 0);

  BakedRenderGridOptions options;
  options.factor = 2;
  options.points_per_axis = 3;
  BakedRenderGrid grid(options);
  EXPECT_DOUBLE_EQ(grid.PointsToBake(training), occupied_cells * 6 * 6 * 6);
  EXPECT_EQ(&grid.GridOr(training), &training) << "nothing baked yet";
  EXPECT_TRUE(grid.Bake(training, BallDensity));
  EXPECT_TRUE(grid.baked());
  EXPECT_EQ(grid.GridOr(training).config().resolution, 16);
  EXPECT_FALSE(grid.Bake(training, BallDensity)) << "baked already";
  grid.Drop();
  EXPECT_EQ(&grid.GridOr(training), &training);

  options.max_points = occupied_cells * 216 - 1;
  BakedRenderGrid over_budget(options);
  EXPECT_EQ(over_budget.PointsToBake(training), 0);
  EXPECT_FALSE(over_budget.Bake(training, BallDensity));
  options.factor = 1;
  BakedRenderGrid off(options);
  EXPECT_FALSE(off.Bake(training, BallDensity));
  EXPECT_EQ(off.Pack(), "") << "nothing to keep";
}

TEST(BakedRenderGrid, TravelsInTheRenderCacheOfItsOwnOptionsOnly) {
  const OccupancyGrid training = BallGrid();
  BakedRenderGridOptions options;
  BakedRenderGrid grid(options);
  ASSERT_TRUE(grid.Bake(training, BallDensity));
  const std::string cache = grid.Pack();

  BakedRenderGrid loaded(options);
  loaded.Unpack(cache, training, kMin, kMax);
  ASSERT_TRUE(loaded.baked());
  EXPECT_EQ(loaded.GridOr(training).PackedOccupancy(), grid.GridOr(training).PackedOccupancy());
  loaded.Unpack("", training, kMin, kMax);
  EXPECT_FALSE(loaded.baked()) << "an empty cache: nothing baked";

  BakedRenderGridOptions finer = options;
  finer.points_per_axis = 3;
  BakedRenderGrid other(finer);
  other.Unpack(cache, training, kMin, kMax);
  EXPECT_FALSE(other.baked()) << "baked with other options: baked again when asked";

  EXPECT_THROW(loaded.Unpack(cache.substr(0, 5), training, kMin, kMax), InputError) << "truncated header";
  EXPECT_THROW(loaded.Unpack(cache.substr(0, cache.size() - 1), training, kMin, kMax), InputError)
      << "a grid of the wrong size";
}

}  // namespace
}  // namespace nerf
