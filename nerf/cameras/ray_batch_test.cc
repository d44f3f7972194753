#include "nerf/cameras/ray_batch.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <tuple>

#include "nerf/cameras/coded_test_scene.h"

namespace nerf {
namespace {

// Three views of different sizes, the middle one held out.
PreparedScene CodedScene() { return CodedTestScene({7, 5, 4}, {3, 4, 6}, 1); }

TEST(RayBatchSampler, EveryEpochDrawsEachTrainingPixelOnce) {
  const PreparedScene scene = CodedScene();
  const int pixels_per_epoch = 7 * 3 + 4 * 6;  // the two training views
  RayBatchSampler sampler(&scene, RayBatchOptions{});
  // Batches of 7 rays that cross the epochs' ends at different places.
  std::vector<std::tuple<int, int, int>> drawn;
  std::set<uint64_t> ids;
  RayBatch batch;
  for (int step = 0; 7 * step < 3 * pixels_per_epoch; ++step) {
    sampler.Sample(7, step, &batch);
    for (int k = 0; k < 7; ++k) {
      const int view = batch.views[k], x = static_cast<int>(batch.pixels[2 * k]),
                y = static_cast<int>(batch.pixels[2 * k + 1]);
      // The ray's target is its own pixel's colour, its origin its view's camera centre.
      EXPECT_EQ(batch.targets[3 * k], view);
      EXPECT_EQ(batch.targets[3 * k + 1], x);
      EXPECT_EQ(batch.targets[3 * k + 2], y);
      EXPECT_FLOAT_EQ(batch.rays[k].origin[0], view);
      EXPECT_EQ(batch.alphas[k], 1.0f);
      EXPECT_TRUE(ids.insert(batch.ray_ids[k]).second) << "ray id " << batch.ray_ids[k] << " drawn twice";
      drawn.emplace_back(view, x, y);
    }
  }
  for (int epoch = 0; epoch < 3; ++epoch) {
    std::map<std::tuple<int, int, int>, int> seen;
    for (int k = epoch * pixels_per_epoch; k < (epoch + 1) * pixels_per_epoch; ++k) ++seen[drawn[k]];
    EXPECT_EQ(seen.size(), static_cast<size_t>(pixels_per_epoch)) << "epoch " << epoch;
    for (const auto& [pixel, count] : seen) {
      EXPECT_NE(std::get<0>(pixel), 1) << "a held-out view's pixel was drawn";
      EXPECT_EQ(count, 1);
    }
  }
  // The order is a fresh permutation each epoch, and the same for the same seed.
  EXPECT_FALSE(std::equal(drawn.begin(), drawn.begin() + pixels_per_epoch, drawn.begin() + pixels_per_epoch));
  RayBatchSampler again(&scene, RayBatchOptions{});
  again.Sample(20, 0, &batch);
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(std::make_tuple(batch.views[k], static_cast<int>(batch.pixels[2 * k]),
                              static_cast<int>(batch.pixels[2 * k + 1])),
              drawn[k]);
  }
}

}  // namespace
}  // namespace nerf
