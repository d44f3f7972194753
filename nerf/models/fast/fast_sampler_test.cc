// The fast model's sampler on its own: samples only in occupied cells, along their rays, in order;
// the step's sample budget cutting whole rays; the distortion term's distances; a reset.
#include "nerf/models/fast/fast_sampler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "datasets/blender_loader.h"
#include "util/test_util.h"

namespace nerf {
namespace {

const PreparedScene& EmbeddedLego() {
  static const PreparedScene scene =
      PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", BlenderOptions{}), {});
  return scene;
}

// Every pixel's ray of the scene's first view.
RayBatch FirstViewRays(const PreparedScene& scene) {
  const PinholeCamera& camera = scene.views[0].camera;
  RayBatch batch;
  ResizeRayBatch(camera.width * camera.height, &batch);
  for (int y = 0, r = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x, ++r) FillRay(scene, r, r, 0, x, y, &batch);
  }
  return batch;
}

FastModelConfig SamplerConfig() {
  FastModelConfig config;
  config.occupancy.resolution = 16;
  return config;
}

// The occupancy grid with only the cells of [0.25, 0.75)^3 (in box coordinates) occupied.
void OccupyTheCentre(FastSampler* sampler) {
  OccupancyGrid& grid = sampler->occupancy();
  const int n = grid.config().resolution;
  for (int z = 0; z < n; ++z) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const bool centre = std::min({x, y, z}) >= n / 4 && std::max({x, y, z}) < 3 * n / 4;
        grid.density()[(z * n + y) * n + x] = centre ? 1e6f : 0.0f;
      }
    }
  }
  grid.RefreshOccupancy();
}

TEST(FastSampler, MarchesAlongEachRayThroughTheOccupiedCellsOnly) {
  const PreparedScene& scene = EmbeddedLego();
  FastSampler sampler(SamplerConfig(), scene);
  OccupyTheCentre(&sampler);
  const RayBatch batch = FirstViewRays(scene);
  const int n_rays = static_cast<int>(batch.rays.size());
  const std::vector<float> jitter(n_rays, 0.5f);
  FastSamples samples;
  samples.targets.assign(batch.targets.begin(), batch.targets.end());
  ASSERT_EQ(sampler.March(batch, jitter, n_rays, 1 << 30, &samples), n_rays) << "no budget cut";
  ASSERT_GT(samples.n_samples(), 0);
  int rays_with_samples = 0;
  for (int r = 0; r < n_rays; ++r) {
    rays_with_samples += samples.counts[r] > 0;
    for (size_t i = samples.offsets[r]; i < samples.offsets[r + 1]; ++i) {
      if (i > samples.offsets[r]) {
        EXPECT_GT(samples.t[i], samples.t[i - 1]) << "in order along the ray";
      }
      EXPECT_GT(samples.deltas[i], 0);
      float expected[3];
      SamplePosition(batch.rays[r], samples.t[i], sampler.box(), expected);
      for (int k = 0; k < 3; ++k) {
        EXPECT_FLOAT_EQ(samples.positions[3 * i + k], expected[k]);
        EXPECT_FLOAT_EQ(samples.directions[3 * i + k], batch.rays[r].viewdir[k]);
        // The cells' edges, with a marching step's slack.
        EXPECT_GE(samples.positions[3 * i + k], 0.25f - 1e-2f) << "sample " << i << " outside the occupied cells";
        EXPECT_LE(samples.positions[3 * i + k], 0.75f + 1e-2f) << "sample " << i << " outside the occupied cells";
      }
    }
  }
  EXPECT_GT(rays_with_samples, 0);
  EXPECT_LT(rays_with_samples, n_rays) << "rays that miss the occupied block have none";

  sampler.Reset();
  FastSamples everywhere;
  everywhere.targets.assign(batch.targets.begin(), batch.targets.end());
  sampler.March(batch, jitter, n_rays, 1 << 30, &everywhere);
  EXPECT_GT(everywhere.n_samples(), samples.n_samples()) << "a reset grid is occupied everywhere";
}

TEST(FastSampler, TheSampleBudgetCutsWholeRaysAndTheirFields) {
  const PreparedScene& scene = EmbeddedLego();
  FastSampler sampler(SamplerConfig(), scene);
  const RayBatch batch = FirstViewRays(scene);
  const int n_rays = static_cast<int>(batch.rays.size());
  const std::vector<float> jitter(n_rays, 0.25f);
  FastSamples all;
  all.targets.assign(batch.targets.begin(), batch.targets.end());
  sampler.March(batch, jitter, n_rays, 1 << 30, &all);
  const size_t budget = all.n_samples() / 3;
  FastSamples cut;
  cut.targets.assign(batch.targets.begin(), batch.targets.end());
  cut.backgrounds.assign(3 * n_rays, 1.0f);
  cut.ray_weights.assign(n_rays, 1.0f);
  const int kept = sampler.March(batch, jitter, n_rays, budget, &cut);
  ASSERT_GT(kept, 0);
  ASSERT_LT(kept, n_rays);
  EXPECT_GE(cut.n_samples(), budget);
  EXPECT_LT(cut.n_samples() - cut.counts[kept - 1], budget) << "the last ray kept crossed the budget";
  EXPECT_EQ(cut.targets.size(), 3u * kept);
  EXPECT_EQ(cut.backgrounds.size(), 3u * kept);
  EXPECT_EQ(cut.ray_weights.size(), static_cast<size_t>(kept));
  for (int r = 0; r < kept; ++r) EXPECT_EQ(cut.counts[r], all.counts[r]) << "the same rays, the same samples";

  sampler.SetDistortionTerm(batch, jitter, 0.01, &cut);
  EXPECT_EQ(cut.distortion_distance.size(), cut.n_samples());
  EXPECT_GT(cut.distortion_width, 0);
  sampler.SetDistortionTerm(batch, jitter, 0, &cut);
  EXPECT_TRUE(cut.distortion_distance.empty()) << "off";
}

}  // namespace
}  // namespace nerf
