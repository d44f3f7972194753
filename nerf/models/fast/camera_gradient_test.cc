// Camera refinement through a whole training step: the camera gradient FastModel::Step computes
// (float, both cores) against the serial double-precision reference FastBatchCameraGradient, and
// that reference against central differences of the training objective with every ray rebuilt
// from the moved cameras (the samples' ray parameters held fixed, as the gradient holds them).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "datasets/blender_loader.h"
#include "nerf/models/fast/camera_gradient.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/fast/tiny_fast_config.h"
#include "util/test_util.h"

namespace nerf {
namespace {

FastModelConfig SmallFastConfig() {
  FastModelConfig config = TinyFastModelConfig();
  config.refine_cameras = "on";
  config.cameras.start_step = 0;
  config.cameras.max_rays = 1 << 20;  // every ray of the step, as the reference takes them
  config.seed = 7;
  return config;
}

// The objective of `samples` with every ray rebuilt from `corrections` and its samples placed at
// their fixed ray parameters.
double ObjectiveWithCameras(const FastModel& model, const PreparedScene& scene, FastSamples samples,
                            const RayCameras& sources, const CameraCorrections& corrections,
                            const std::vector<double>& params) {
  for (int r = 0; r < samples.n_rays(); ++r) {
    double p[kCameraParams];
    corrections.CameraParams(sources.camera[r], p);
    const PreparedView& view = scene.views[sources.view[r]];
    const Ray<float> ray = CorrectedCameraRay(view.camera, view.world_from_cam, sources.pixel[2 * r],
                                              sources.pixel[2 * r + 1], scene.space, p);
    for (size_t i = samples.offsets[r]; i < samples.offsets[r + 1]; ++i) {
      SamplePosition(ray, samples.t[i], model.box(), &samples.positions[3 * i]);
      for (int k = 0; k < 3; ++k) samples.directions[3 * i + k] = ray.viewdir[k];
    }
  }
  std::vector<double> grads(params.size());
  return FastObjective(FastBatchLossAndGradient(model.layout(), params.data(), samples, grads.data()), samples);
}

TEST(CameraGradient, StepMatchesDoublePrecisionAndCentralDifferencesOfTheWholeRayPath) {
  BlenderOptions blender;
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", blender), {});
  FastModel model(SmallFastConfig(), &scene);
  for (int step = 0; step < 40; ++step) model.Step();
  ASSERT_NE(model.cameras(), nullptr);
  // The corrections the next step's rays are built from (its Adam update comes after).
  CameraCorrections before(model.cameras()->n_cameras(), CameraRefinementOptions{});
  before.params() = model.cameras()->params();
  const std::vector<double> params(model.params().begin(), model.params().end());
  ASSERT_TRUE(model.Step().non_finite.empty());
  const FastSamples& samples = model.last_samples();
  const RayCameras sources = model.LastRayCameras();
  const std::vector<Ray<float>> rays(model.last_rays().begin(), model.last_rays().begin() + samples.n_rays());
  ASSERT_GT(samples.n_samples(), 1000u);

  FastBatchCameraGradient(model.layout(), params.data(), samples, rays, model.box(), sources, scene, &before);
  const std::vector<double>& reference = before.gradient();
  const std::vector<double>& step_gradient = model.cameras()->gradient();
  double diff = 0, norm = 0;
  for (size_t k = 0; k < reference.size(); ++k) {
    diff += (step_gradient[k] - reference[k]) * (step_gradient[k] - reference[k]);
    norm += reference[k] * reference[k];
  }
  ASSERT_GT(norm, 0.0);
  EXPECT_LT(std::sqrt(diff / norm), 1e-4) << "float parallel pass against the double reference";

  // Central differences: the 6 parameters of the two cameras with the largest gradient, and phi.
  std::vector<int> order(before.n_cameras());
  std::iota(order.begin(), order.end(), 0);
  auto camera_norm = [&](int k) {
    double sum = 0;
    for (int i = 0; i < 6; ++i) sum += reference[6 * k + i] * reference[6 * k + i];
    return sum;
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return camera_norm(a) > camera_norm(b); });
  std::vector<size_t> probed = {reference.size() - 1};
  for (int c = 0; c < 2; ++c) {
    for (int i = 0; i < 6; ++i) probed.push_back(6 * order[c] + i);
  }
  double largest = 0;
  for (size_t k : probed) largest = std::max(largest, std::abs(reference[k]));
  for (size_t k : probed) {
    const double h = 1e-4;
    CameraCorrections moved = before;
    moved.params()[k] = before.params()[k] + h;
    const double plus = ObjectiveWithCameras(model, scene, samples, sources, moved, params);
    moved.params()[k] = before.params()[k] - h;
    const double minus = ObjectiveWithCameras(model, scene, samples, sources, moved, params);
    const double numeric = (plus - minus) / (2 * h);
    EXPECT_NEAR(reference[k], numeric, 5e-3 * largest + 1e-2 * std::abs(numeric)) << "camera parameter " << k;
  }
}

}  // namespace
}  // namespace nerf
