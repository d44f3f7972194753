#include "pipeline/heldout_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nerf/models/stub_model.h"

namespace nerf {
namespace {

// A colour that depends only on the camera-space ray through a pixel's centre, as a trained field's
// render does: a window or strided camera must give the same colour at the same pixel.
float ColourOfRay(double u, double v, int channel) {
  return static_cast<float>(0.5 + 0.35 * std::sin(9.0 * u + 5.0 * v * v + 2.1 * channel) * std::cos(7.0 * v - u));
}

class RayColourModel : public StubModel {
 public:
  RenderedImage Render(const PinholeCamera& camera, const Eigen::Matrix4d&) const override {
    RenderedImage image(camera.width, camera.height);
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const double u = (x + 0.5 - camera.cx) / camera.fx, v = (y + 0.5 - camera.cy) / camera.fy;
        for (int c = 0; c < 3; ++c) image.rgb.at(x, y, c) = ColourOfRay(u, v, c);
      }
    }
    return image;
  }
};

// Held-out photos: the model's image plus errors of every scale (smooth bands, blotches, pixel
// noise), different per view, so that PSNR and SSIM are far from their limits.
PreparedScene SceneWithErrors() {
  PreparedScene scene;
  const RayColourModel model;
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.04f);
  for (int k = 0; k < 4; ++k) {
    PreparedView view;
    view.name = "view_" + std::to_string(k);
    view.split = Split::kTest;
    view.camera = {400 + 20 * k, 300, 380.0, 380.0, 205.0 + 7 * k, 148.0};
    view.world_from_cam = Eigen::Matrix4d::Identity();
    view.rgb = model.Render(view.camera, view.world_from_cam).rgb;
    for (int y = 0; y < view.camera.height; ++y) {
      for (int x = 0; x < view.camera.width; ++x) {
        const float band = 0.06f * std::sin(0.05f * x + 0.3f * k) * (y > 150 ? 1.5f : 0.5f);
        const float blotch = ((x / 37 + y / 23 + k) % 5 == 0) ? 0.1f : 0.0f;
        for (int c = 0; c < 3; ++c) view.rgb.at(x, y, c) += band + blotch + noise(rng);
      }
    }
    scene.views.push_back(std::move(view));
  }
  return scene;
}

TEST(HeldOutEstimator, AgreesWithTheFullImagesOnTheSameViews) {
  const PreparedScene scene = SceneWithErrors();
  const std::vector<int> views = {0, 1, 2, 3};
  const RayColourModel model;
  const HeldOutMetrics full = EvaluateFull(model, scene, views);
  const HeldOutEstimator estimator(scene, views, /*seed=*/3);
  EXPECT_GT(estimator.stride(), 1);  // a real subset: ~500 k pixels, 60 k of them used
  const HeldOutMetrics estimate = estimator.Evaluate(model);
  ASSERT_EQ(estimate.view_psnr.size(), 4u);
  EXPECT_GT(full.psnr, 18.0);
  EXPECT_LT(full.psnr, 30.0);
  EXPECT_LT(full.ssim, 0.9);
  EXPECT_NEAR(estimate.psnr, full.psnr, 0.1);
  EXPECT_NEAR(estimate.ssim, full.ssim, 0.01);
  // Each view's PSNR alone is close too: the subset is spread over the whole image.
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(estimate.view_psnr[k], full.view_psnr[k], 0.2) << k;
}

// The report states how the estimate was taken: the views and the pixel stride.
TEST(HeldOutEstimator, DescribesWhatItMeasures) {
  const PreparedScene scene = SceneWithErrors();
  const HeldOutEstimator estimator(scene, {0, 1, 2, 3});
  const std::string description = estimator.Description();
  EXPECT_NE(description.find("4 held-out views"), std::string::npos) << description;
  EXPECT_NE(description.find("every " + std::to_string(estimator.stride())), std::string::npos) << description;
}

}  // namespace
}  // namespace nerf
