#include "nerf/models/fast/occluded_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nerf/core/random.h"
#include "nerf/rendering/volume_rendering.h"

namespace nerf {
namespace {

struct Rays {
  std::vector<int> counts;
  std::vector<size_t> offsets = {0};
  std::vector<float> deltas, densities;  // per sample
  void Add(int count, float delta, float density) {
    counts.push_back(count);
    offsets.push_back(offsets.back() + count);
    deltas.insert(deltas.end(), count, delta);
    densities.insert(densities.end(), count, density);
  }
};

// Each sample's density from the table, counting how often each was asked for.
// The slots must be the samples' places in the order asked for.
OccludedSampleCut Cut(const Rays& rays, float min_transmittance, int first_wave, std::vector<int>* asked) {
  asked->assign(rays.densities.size(), 0);
  std::vector<uint32_t> order;
  OccludedSampleCut cut = CutOccludedSamples(rays.counts, rays.offsets, rays.deltas.data(), min_transmittance,
                                             first_wave, [&](const uint32_t* samples, size_t n, float* densities) {
                                               for (size_t k = 0; k < n; ++k) {
                                                 densities[k] = rays.densities[samples[k]];
                                                 ++(*asked)[samples[k]];
                                                 order.push_back(samples[k]);
                                               }
                                             });
  EXPECT_EQ(order.size(), cut.evaluated);
  for (size_t j = 0; j < order.size(); ++j) EXPECT_EQ(cut.slot[order[j]], j);
  return cut;
}

TEST(CutOccludedSamples, ConstantDensityRayEndsWhereItsTransmittanceFallsBelowTheMinimum) {
  // sigma delta = 0.5: T after n samples is exp(-n / 2) < 0.01 first at n = 10.
  Rays rays;
  rays.Add(100, 0.25f, 2.0f);
  std::vector<int> asked;
  const OccludedSampleCut cut = Cut(rays, 0.01f, 8, &asked);
  EXPECT_EQ(cut.visible[0], 10);
  // Waves of 8 and 16 samples: the cut falls in the second, which ends at sample 24.
  EXPECT_EQ(cut.evaluated, 24u);
  for (int k = 0; k < 100; ++k) EXPECT_EQ(asked[k], k < 24 ? 1 : 0) << k;
}

TEST(CutOccludedSamples, EmptyAndTransparentRaysKeepAllTheirSamples) {
  Rays rays;
  rays.Add(0, 0.1f, 1.0f);
  rays.Add(37, 0.1f, 0.0f);
  rays.Add(0, 0.1f, 1.0f);
  std::vector<int> asked;
  const OccludedSampleCut cut = Cut(rays, 0.01f, 8, &asked);
  EXPECT_EQ(cut.visible, (std::vector<int>{0, 37, 0}));
  EXPECT_EQ(cut.evaluated, 37u);
}

TEST(CutOccludedSamples, KeepsWhatWalkingEveryRayKeepsAndEvaluatesEachSampleOnce) {
  RandomStream random(7, 0);
  Rays rays;
  for (int r = 0; r < 500; ++r) {
    const int count = static_cast<int>(random.Below(80));
    rays.counts.push_back(count);
    rays.offsets.push_back(rays.offsets.back() + count);
    // Mostly empty space with a surface somewhere along most rays.
    const int surface = static_cast<int>(random.Below(100));
    for (int k = 0; k < count; ++k) {
      rays.deltas.push_back(static_cast<float>(0.01 + 0.1 * random.Uniform()));
      rays.densities.push_back(k >= surface ? static_cast<float>(50 * random.Uniform()) : 0.05f);
    }
  }
  for (const int first_wave : {1, 3, 8, 1000}) {
    for (const float min_transmittance : {0.0f, 1e-2f, 0.5f}) {
      std::vector<int> asked;
      const OccludedSampleCut cut = Cut(rays, min_transmittance, first_wave, &asked);
      size_t evaluated = 0;
      for (size_t r = 0; r < rays.counts.size(); ++r) {
        float transmittance = 1;
        int n = 0;
        while (n < rays.counts[r] && transmittance >= min_transmittance) {
          const size_t i = rays.offsets[r] + n;
          transmittance = CompositeSample(transmittance, rays.densities[i], rays.deltas[i]).transmittance;
          ++n;
        }
        ASSERT_EQ(cut.visible[r], n) << "ray " << r << ", first wave " << first_wave << ", min T " << min_transmittance;
        // What was evaluated of the ray: a prefix, holding the kept samples, that ends at a wave's end.
        int prefix = 0;
        while (prefix < rays.counts[r] && asked[rays.offsets[r] + prefix] == 1) ++prefix;
        for (int k = prefix; k < rays.counts[r]; ++k) ASSERT_EQ(asked[rays.offsets[r] + k], 0) << r << " " << k;
        int wave_end = 0;
        for (int wave = first_wave; wave_end < n; wave *= 2) wave_end += wave;
        EXPECT_EQ(prefix, std::min(wave_end, rays.counts[r])) << "ray " << r;
        for (int k = 0; k < n; ++k) EXPECT_LT(cut.slot[rays.offsets[r] + k], cut.evaluated);
        evaluated += prefix;
      }
      EXPECT_EQ(cut.evaluated, evaluated);
      if (min_transmittance == 0.0f) EXPECT_EQ(cut.evaluated, rays.densities.size());
    }
  }
}

}  // namespace
}  // namespace nerf
