#include "nerf/cameras/ray_batch.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <tuple>

namespace nerf {
namespace {

// Three views of different sizes, the middle one held out; every pixel's colour names its view
// and position, so a drawn ray's target says where it came from.
PreparedScene CodedScene() {
  PreparedScene scene;
  const int widths[] = {7, 5, 4}, heights[] = {3, 4, 6};
  for (int v = 0; v < 3; ++v) {
    PreparedView view;
    view.split = v == 1 ? Split::kTest : Split::kTrain;
    view.camera = {widths[v], heights[v], 10.0, 10.0, widths[v] / 2.0, heights[v] / 2.0};
    view.world_from_cam = Eigen::Matrix4d::Identity();
    view.world_from_cam(0, 3) = v;
    view.rgb = Image(widths[v], heights[v], 3);
    for (int y = 0; y < heights[v]; ++y) {
      for (int x = 0; x < widths[v]; ++x) {
        view.rgb.at(x, y, 0) = v;
        view.rgb.at(x, y, 1) = x;
        view.rgb.at(x, y, 2) = y;
      }
    }
    scene.views.push_back(std::move(view));
  }
  return scene;
}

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
