// A whole training step of each model, in double precision: the gradient that Step hands to Adam
// (float, chunks of rays on both cores, per-thread buffers, the hash scatter split by level) must
// equal the serial double-precision reference on the same rays and samples, and that reference
// must equal central differences of the training objective.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <vector>

#include "datasets/blender_loader.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/fast/tiny_fast_config.h"
#include "nerf/models/seed/seed_loss.h"
#include "nerf/models/seed/trainer.h"
#include "util/test_util.h"

namespace nerf {
namespace {

// ||a - b|| / ||b||.
double RelativeNormError(const std::vector<float>& a, const std::vector<double>& b) {
  double diff = 0, norm = 0;
  for (size_t k = 0; k < b.size(); ++k) {
    diff += (a[k] - b[k]) * (a[k] - b[k]);
    norm += b[k] * b[k];
  }
  return std::sqrt(diff / norm);
}

// Parameters in [begin, end) to probe: the `n_largest` with the largest gradient and `n_random`
// others (fixed seed).
std::vector<size_t> ProbedParameters(const std::vector<double>& grads, size_t begin, size_t end, int n_largest,
                                     int n_random) {
  std::vector<size_t> order(end - begin);
  std::iota(order.begin(), order.end(), begin);
  std::partial_sort(order.begin(), order.begin() + n_largest, order.end(),
                    [&](size_t a, size_t b) { return std::abs(grads[a]) > std::abs(grads[b]); });
  std::vector<size_t> probed(order.begin(), order.begin() + n_largest);
  uint64_t state = 12345;
  for (int k = 0; k < n_random; ++k) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    probed.push_back(begin + (state >> 33) % (end - begin));
  }
  return probed;
}

// Central differences of `loss` at `params` for each probed parameter against `grads`.
void ExpectCentralDifferencesMatch(const std::function<double(const std::vector<double>&)>& loss,
                                   std::vector<double> params, const std::vector<double>& grads,
                                   const std::vector<size_t>& probed) {
  double largest = 0;
  for (double g : grads) largest = std::max(largest, std::abs(g));
  ASSERT_GT(largest, 0.0);
  for (size_t k : probed) {
    const double h = 1e-6 * std::max(1.0, std::abs(params[k]));
    const double original = params[k];
    params[k] = original + h;
    const double plus = loss(params);
    params[k] = original - h;
    const double minus = loss(params);
    params[k] = original;
    const double numeric = (plus - minus) / (2 * h);
    EXPECT_NEAR(grads[k], numeric, 1e-6 * largest + 1e-5 * std::abs(numeric)) << "parameter " << k;
  }
}

PreparedScene EmbeddedLego(bool half_res) {
  BlenderOptions blender;
  blender.half_res = half_res;
  return PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", blender), {});
}

// One FastModel step against the serial double-precision reference, and that against central
// differences of the objective. `progress`: the run's fraction done, given before each step.
void ExpectFastStepGradientMatches(const FastModelConfig& config, double progress,
                                   const std::vector<float>& level_weights) {
  const PreparedScene scene = EmbeddedLego(false);
  FastModel model(config, &scene);
  model.SetRunProgress(progress);
  for (int step = 0; step < 40; ++step) model.Step();  // past the occupancy grid's first updates
  const std::vector<double> params(model.params().begin(), model.params().end());
  const StepStats stats = model.Step();
  ASSERT_TRUE(stats.non_finite.empty());
  const FastSamples& samples = model.last_samples();
  ASSERT_GT(samples.n_samples(), 1000u);
  ASSERT_FALSE(samples.backgrounds.empty());
  ASSERT_FALSE(samples.distortion_distance.empty());
  if (config.error_sampling > 0) {  // the rays weigh differently in the objective
    ASSERT_EQ(samples.ray_weights.size(), static_cast<size_t>(samples.n_rays()));
    const auto [lightest, heaviest] = std::minmax_element(samples.ray_weights.begin(), samples.ray_weights.end());
    EXPECT_LT(*lightest, 0.9f * *heaviest);
  }

  std::vector<double> grads(params.size());
  const FastLossTerms terms =
      FastBatchLossAndGradient(model.layout(), params.data(), samples, grads.data(), level_weights);
  EXPECT_NEAR(terms.squared_error / (3.0 * samples.n_rays()), stats.loss, 1e-5 * stats.loss);
  EXPECT_GT(terms.distortion, 0.0);
  const std::vector<float> step_gradient(model.last_gradient().begin(), model.last_gradient().end());
  const double float_error = RelativeNormError(step_gradient, grads);
  std::cout << "fast model: " << samples.n_rays() << " rays, " << samples.n_samples()
            << " samples; Step's float gradient vs double: relative error " << float_error << "\n";
  EXPECT_LT(float_error, 1e-4);

  const size_t grid_end = model.layout().grid().n_params();
  std::vector<size_t> probed = ProbedParameters(grads, 0, grid_end, 12, 4);
  const std::vector<size_t> mlp = ProbedParameters(grads, grid_end, params.size(), 12, 8);
  probed.insert(probed.end(), mlp.begin(), mlp.end());
  std::vector<double> scratch(params.size());
  ExpectCentralDifferencesMatch(
      [&](const std::vector<double>& p) {
        return FastObjective(
            FastBatchLossAndGradient(model.layout(), p.data(), samples, scratch.data(), level_weights), samples);
      },
      params, grads, probed);
}

FastModelConfig DistortionOnFromTheStart() {
  FastModelConfig config = TinyFastModelConfig();
  config.distortion_weight = 0.1;
  config.distortion_start_step = 0;
  config.seed = 5;
  return config;
}

// The fast model on lego (random backgrounds) with the distortion loss on: every term of its
// objective is in play.
TEST(StepGradient, FastModelStepMatchesDoublePrecisionAndCentralDifferences) {
  ExpectFastStepGradientMatches(DistortionOnFromTheStart(), 0.0, {});
}

// Rays drawn from the error map (nerf/cameras/error_map.h): each ray's terms weighed by its loss weight.
TEST(StepGradient, FastModelStepWithErrorMapRayWeightsMatchesDoublePrecisionAndCentralDifferences) {
  FastModelConfig config = DistortionOnFromTheStart();
  config.error_sampling = 0.5;
  ExpectFastStepGradientMatches(config, 0.0, {});
}

// Coarse-to-fine (camera refinement's level weights) a third of the way: some levels partly open.
// The cameras themselves start later, so only the field's gradient is in play.
TEST(StepGradient, FastModelStepWithLevelsHalfOpenMatchesDoublePrecisionAndCentralDifferences) {
  FastModelConfig config = DistortionOnFromTheStart();
  config.refine_cameras = "on";
  config.cameras.start_step = 1000000;
  config.cameras.coarse_to_fine_end = 1.0;
  const std::vector<float> weights = CoarseToFineWeights(config.field.grid.levels, 0.3, 1.0);
  ASSERT_GT(std::count_if(weights.begin(), weights.end(), [](float w) { return w > 0 && w < 1; }), 0);
  ExpectFastStepGradientMatches(config, 0.3, weights);
}

NerfModelConfig TinySeedModel(const PreparedScene& scene, int n_importance) {
  NerfModelConfig model;
  model.depth = model.depth_fine = 3;
  model.width = model.width_fine = 16;
  model.skips = {1};
  model.n_samples = 16;
  model.n_importance = n_importance;
  model.raw_noise_std = 0.5;  // the density noise is part of the training objective
  model.white_background = scene.white_background;
  return model;
}

// The seed model, coarse only (every parameter probed) and coarse + fine (the fine network's
// parameters probed: moving a coarse parameter also moves the fine samples, whose placement the
// objective holds fixed).
TEST(StepGradient, SeedTrainerStepMatchesDoublePrecisionAndCentralDifferences) {
  const PreparedScene scene = EmbeddedLego(true);
  for (const int n_importance : {0, 16}) {
    SCOPED_TRACE(n_importance == 0 ? "coarse only" : "coarse + fine");
    TrainOptions options;
    options.batch_rays = 48;
    options.chunk_rays = 8;
    options.learning_rate = 2e-3;
    options.seed = 2;
    const NerfModelConfig model = TinySeedModel(scene, n_importance);
    NerfTrainer trainer(model, options, &scene);
    for (int step = 0; step < 20; ++step) trainer.Step();
    const std::vector<double> params(trainer.params().begin(), trainer.params().end());
    const StepStats stats = trainer.Step();
    ASSERT_TRUE(stats.non_finite.empty());
    const RayBatch& batch = trainer.last_batch();

    const NerfRenderer<double> renderer(model);
    std::vector<double> grads(params.size());
    const double loss = SeedBatchLossAndGradient(renderer, params.data(), batch, options.seed, grads.data());
    EXPECT_NEAR(loss, stats.loss, 1e-5 * stats.loss);
    const double float_error = RelativeNormError(trainer.last_gradient(), grads);
    std::cout << "seed model (" << n_importance << " fine samples): Step's float gradient vs double: relative error "
              << float_error << "\n";
    EXPECT_LT(float_error, 1e-4);

    const size_t first = n_importance > 0 ? renderer.fine_offset() : 0;
    const std::vector<size_t> probed = ProbedParameters(grads, first, params.size(), 16, 16);
    std::vector<double> scratch(params.size());
    ExpectCentralDifferencesMatch(
        [&](const std::vector<double>& p) {
          return SeedBatchLossAndGradient(renderer, p.data(), batch, options.seed, scratch.data());
        },
        params, grads, probed);
  }
}

}  // namespace
}  // namespace nerf
