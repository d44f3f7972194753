#include "nerf/cameras/error_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "nerf/cameras/coded_test_scene.h"
#include "util/error.h"

namespace nerf {
namespace {

// Three views whose sizes are not multiples of the cell (border cells are partial), the middle one
// held out.
PreparedScene CodedScene() { return CodedTestScene({20, 6, 9}, {12, 5, 17}, 1); }

constexpr int kTrainingPixels = 20 * 12 + 9 * 17;

// Records a squared error of 3 e^2 (RMS e) for every training pixel, `times` times over.
void RecordEveryPixel(const PreparedScene& scene, ErrorMapSampler* sampler, double (*rms)(int view, int x, int y),
                      int times) {
  RayBatch batch;
  std::vector<float> errors;
  for (int v : {0, 2}) {
    const PinholeCamera& camera = scene.views[v].camera;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        batch.views.push_back(v);
        batch.pixels.push_back(x);
        batch.pixels.push_back(y);
        errors.push_back(static_cast<float>(3 * rms(v, x, y) * rms(v, x, y)));
      }
    }
  }
  for (int k = 0; k < times; ++k) sampler->Record(batch, errors.data(), static_cast<int>(errors.size()));
}

// Large errors in view 2's first cell (pixels x < 8, y < 8), small ones elsewhere.
double HotCornerRms(int view, int x, int y) { return view == 2 && x < 8 && y < 8 ? 0.4 : 0.02; }

TEST(ErrorMapSampler, DrawsInProportionToAreaAndErrorWithMatchingLossWeights) {
  const PreparedScene scene = CodedScene();
  ErrorMapOptions options;
  options.mined_fraction = 0.5;
  options.correction = 0.6;
  options.error_update = 1.0;  // a cell's error is its last ray's
  options.rebuild_interval = 1;
  ErrorMapSampler sampler(&scene, options);
  // Before any record every cell's error is 1: the mined half goes to the cells equally.
  RecordEveryPixel(scene, &sampler, HotCornerRms, 1);
  RayBatch batch;
  std::vector<float> weights;
  sampler.Sample(1, &batch, &weights);  // rebuilds from the records
  EXPECT_NEAR(sampler.CellError(2, 3, 3), 0.4f, 1e-6);
  EXPECT_NEAR(sampler.CellError(0, 19, 11), 0.02f, 1e-6);
  // The pixels' probabilities: the formula of error_map.h, summing to 1.
  const double total_error = 0.4 + 0.02 * (3 * 2 + 2 * 3 - 1);  // view 0: 3 x 2 cells, view 2: 2 x 3
  double sum = 0;
  std::map<std::tuple<int, int, int>, double> probability;
  for (int v : {0, 2}) {
    const PinholeCamera& camera = scene.views[v].camera;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const int cell_w = std::min(8, camera.width - x / 8 * 8), cell_h = std::min(8, camera.height - y / 8 * 8);
        const double expected = (0.5 / kTrainingPixels) + 0.5 * HotCornerRms(v, x, y) / total_error / (cell_w * cell_h);
        EXPECT_NEAR(sampler.PixelProbability(v, x, y), expected, 1e-6 * expected) << v << " " << x << " " << y;
        probability[{v, x, y}] = expected;
        sum += sampler.PixelProbability(v, x, y);
      }
    }
  }
  EXPECT_NEAR(sum, 1.0, 1e-6);
  // Draws: every ray is its own pixel's, never from the held-out view, hot cells as often as their
  // probability says, and loss weights (p_uniform / p)^0.6 up to the batch's normalisation to mean 1.
  const int n = 40000;
  sampler.Sample(n, &batch, &weights);
  ASSERT_EQ(weights.size(), static_cast<size_t>(n));
  int hot = 0;
  double mean_weight = 0, scale = 0;
  for (int k = 0; k < n; ++k) {
    const int v = batch.views[k], x = static_cast<int>(batch.pixels[2 * k]),
              y = static_cast<int>(batch.pixels[2 * k + 1]);
    ASSERT_NE(v, 1);
    EXPECT_EQ(batch.targets[3 * k], v);
    EXPECT_EQ(batch.targets[3 * k + 1], x);
    EXPECT_EQ(batch.targets[3 * k + 2], y);
    hot += v == 2 && x < 8 && y < 8;
    const double unnormalised = std::pow(1.0 / kTrainingPixels / probability[{v, x, y}], 0.6);
    if (k == 0) scale = weights[0] / unnormalised;
    EXPECT_NEAR(weights[k], scale * unnormalised, 1e-4 * weights[k]);
    mean_weight += weights[k] / n;
  }
  EXPECT_NEAR(mean_weight, 1.0, 1e-4);
  const double p_hot = 64.0 * probability[{2, 0, 0}];  // 0.5 * 64 / 393 + 0.5 * 0.4 / 0.62
  EXPECT_NEAR(static_cast<double>(hot) / n, p_hot, 4 * std::sqrt(p_hot * (1 - p_hot) / n));
}

TEST(ErrorMapSampler, FullCorrectionKeepsTheUniformMeanOfAnyPixelFunction) {
  // With correction 1 the weighted mean over drawn rays estimates the mean over all pixels, however
  // the errors skew the draw (here towards view 2's first cell).
  const PreparedScene scene = CodedScene();
  ErrorMapOptions options;
  options.mined_fraction = 0.8;
  options.correction = 1.0;
  options.error_update = 1.0;
  options.rebuild_interval = 1;
  ErrorMapSampler sampler(&scene, options);
  RecordEveryPixel(scene, &sampler, HotCornerRms, 1);
  auto f = [](int v, int x, int y) { return v == 0 ? 1.0 + 0.1 * x : 3.0 - 0.2 * y; };
  double uniform_mean = 0;
  for (int v : {0, 2}) {
    for (int y = 0; y < scene.views[v].camera.height; ++y) {
      for (int x = 0; x < scene.views[v].camera.width; ++x) uniform_mean += f(v, x, y) / kTrainingPixels;
    }
  }
  RayBatch batch;
  std::vector<float> weights;
  double weighted = 0, unweighted = 0;
  const int n = 100000;
  sampler.Sample(n, &batch, &weights);
  for (int k = 0; k < n; ++k) {
    const double value =
        f(batch.views[k], static_cast<int>(batch.pixels[2 * k]), static_cast<int>(batch.pixels[2 * k + 1]));
    weighted += weights[k] * value / n;
    unweighted += value / n;
  }
  EXPECT_NEAR(weighted, uniform_mean, 0.01 * uniform_mean);
  EXPECT_GT(std::abs(unweighted - uniform_mean), 0.05 * uniform_mean);  // the draw itself is skewed
}

TEST(ErrorMapSampler, RunningMeanAndRejectedOptions) {
  const PreparedScene scene = CodedScene();
  ErrorMapOptions options;
  options.error_update = 0.25;
  ErrorMapSampler sampler(&scene, options);
  RayBatch batch;
  batch.views = {0};
  batch.pixels = {2, 3};
  const float squared = 3 * 0.2f * 0.2f;  // RMS 0.2
  sampler.Record(batch, &squared, 1);
  EXPECT_NEAR(sampler.CellError(0, 7, 7), 1.0f + 0.25f * (0.2f - 1.0f), 1e-6);
  const float not_finite = NAN;
  sampler.Record(batch, &not_finite, 1);  // ignored
  EXPECT_NEAR(sampler.CellError(0, 0, 0), 0.8f, 1e-6);
  for (double bad : {-0.1, 1.0}) {
    ErrorMapOptions o;
    o.mined_fraction = bad;
    EXPECT_THROW(ErrorMapSampler(&scene, o), InputError);
  }
  ErrorMapOptions o;
  o.correction = 1.5;
  EXPECT_THROW(ErrorMapSampler(&scene, o), InputError);
}

}  // namespace
}  // namespace nerf
