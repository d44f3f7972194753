// Known answers for the fast model's renderer: a field of constant density sigma and constant colour
// c seen through the sampling box. Along a ray with N lattice samples in the box, each sample has
// opacity alpha = 1 - exp(-sigma * step), so the pixel's opacity is 1 - (1 - alpha)^N (up to the
// 1e-10 that compositing adds per sample, and early termination once below min_transmittance) and
// its colour c * opacity + (1 - opacity) on the white background.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <tuple>
#include <vector>

#include "datasets/blender_loader.h"
#include "nerf/cameras/rays.h"
#include "nerf/core/checkpoint.h"
#include "nerf/models/fast/fast_model.h"
#include "util/test_util.h"

namespace nerf {
namespace {

// The fast model on a small hash grid (tables of 2^log2_table_size entries, finest level
// finest_resolution), which the embedded scenes need no more than.
FastModelConfig SmallGridConfig(int log2_table_size = 12, double finest_resolution = 64) {
  FastModelConfig config;
  config.field.grid.log2_table_size = log2_table_size;
  config.field.grid.finest_resolution = finest_resolution;
  return config;
}

// Zero tables and weights; the density head's bias makes the density sigma, the colour head's
// biases the colour.
void MakeConstantField(const FastFieldLayout& layout, double sigma, const double colour[3], float* params) {
  std::fill(params, params + layout.n_params(), 0.0f);
  const DenseLayerShape density_out = layout.density().shape(layout.density().n_layers() - 1);
  params[layout.density_offset() + density_out.offset + density_out.in * density_out.out] =
      static_cast<float>(std::log(sigma));
  const DenseLayerShape colour_out = layout.colour().shape(layout.colour().n_layers() - 1);
  for (int ch = 0; ch < 3; ++ch) {
    params[layout.colour_offset() + colour_out.offset + colour_out.in * colour_out.out + ch] =
        static_cast<float>(std::log(colour[ch] / (1 - colour[ch])));
  }
}

// The optical thickness of one sample (sigma * step), and whether rendering marches a grid baked
// finer from the field (render_occupancy_factor) or the training grid.
class ConstantFieldRender : public ::testing::TestWithParam<std::tuple<double, bool>> {};

TEST_P(ConstantFieldRender, TransmitsExpOfMinusSigmaTimesDistance) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  ASSERT_TRUE(scene.white_background);
  FastModelConfig config = SmallGridConfig();
  const auto [sigma_step, refined] = GetParam();
  config.occupancy.resolution = 32;
  config.render_occupancy_factor = refined ? 2 : 1;
  config.render_occupancy_max_points = 1e12;
  config.max_skipped_colour_weight = 0;  // every sample coloured (the bound is tested below)
  FastModel model(config, &scene);
  const double sigma = sigma_step / model.box().step;
  const double colour[3] = {0.2, 0.5, 0.9};
  MakeConstantField(model.layout(), sigma, colour, model.params().data());

  const PreparedView& view = scene.views[scene.ViewsInSplit(Split::kTest)[0]];
  model.PrepareForRendering();
  EXPECT_EQ(&model.RenderOccupancy() != &model.occupancy(), refined);
  const RenderedImage image = model.Render(view.camera, view.world_from_cam);
  const double alpha = -std::expm1(-sigma_step);
  // The baked grid holds only cells that one sample would make at least opacity_threshold opaque
  // (the training grid holds every cell until its first update).
  if (refined && alpha < config.occupancy.opacity_threshold) {
    for (size_t p = 0; p < image.opacity.size(); ++p) ASSERT_EQ(image.opacity[p], 0.0f) << "pixel " << p;
    return;
  }
  int checked = 0;
  for (int y = 0; y < view.camera.height; y += 7) {
    for (int x = 0; x < view.camera.width; x += 7) {
      const Ray<float> ray = CastRay<float>(CameraRay(view.camera, view.world_from_cam, x, y, scene.space));
      std::vector<float> t(config.max_samples_per_ray);
      const int n = MarchRay(ray, 0.5f, model.box(), model.occupancy(), config.max_samples_per_ray, t.data());
      if (n == 0) continue;
      const double transmitted = std::pow(1 - alpha, n);
      const size_t p = static_cast<size_t>(y) * view.camera.width + x;
      // Early termination stops below min_transmittance, leaving at most that much light unseen;
      // otherwise float sums over n samples.
      const double min_transmittance = config.min_transmittance;
      const double tolerance = transmitted < min_transmittance ? 1.1 * min_transmittance : 1e-6 * n + 1e-5;
      EXPECT_NEAR(image.opacity[p], 1 - transmitted, tolerance) << x << "," << y << " n " << n;
      for (int ch = 0; ch < 3; ++ch) {
        const double expected = colour[ch] * (1 - transmitted) + transmitted;
        EXPECT_NEAR(image.rgb.pixels[3 * p + ch], expected, tolerance + 1e-5) << x << "," << y;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);

  // Turned to face away from the box (the camera stands outside it), every ray misses: background.
  Eigen::Matrix4d away_from_box = view.world_from_cam;
  away_from_box.topLeftCorner<3, 3>() *= Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const RenderedImage background = model.Render(view.camera, away_from_box);
  for (size_t p = 0; p < background.opacity.size(); ++p) {
    ASSERT_EQ(background.opacity[p], 0.0f) << "pixel " << p;
    for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(background.rgb.pixels[3 * p + ch], 1.0f) << "pixel " << p;
  }
}

// Thin (the ray stays partly transparent), medium, and opaque within a few samples.
INSTANTIATE_TEST_SUITE_P(Thickness, ConstantFieldRender,
                         ::testing::Combine(::testing::Values(1e-3, 1e-2, 0.03, 0.5), ::testing::Bool()));

// Thin constant fog, where most samples' weights are small: the colours rendering leaves out
// (max_skipped_colour_weight) change no channel of a pixel by more than that bound, and do leave
// some out.
TEST(FastModel, SkippedColoursChangeAPixelByAtMostTheirBound) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = SmallGridConfig();
  config.render_occupancy_factor = 1;
  config.max_skipped_colour_weight = 0;
  FastModel exact(config, &scene);
  config.max_skipped_colour_weight = 0.02;
  FastModel skipping(config, &scene);
  const double colour[3] = {0.2, 0.5, 0.9};
  MakeConstantField(exact.layout(), 2e-3 / exact.box().step, colour, exact.params().data());
  MakeConstantField(skipping.layout(), 2e-3 / skipping.box().step, colour, skipping.params().data());
  const PreparedView& view = scene.views[scene.ViewsInSplit(Split::kTest)[0]];
  FastRenderStats exact_stats, skipping_stats;
  const RenderedImage expected = exact.Render(view.camera, view.world_from_cam, &exact_stats);
  const RenderedImage image = skipping.Render(view.camera, view.world_from_cam, &skipping_stats);
  double largest = 0;
  for (size_t k = 0; k < image.rgb.pixels.size(); ++k) {
    const double change = std::abs(image.rgb.pixels[k] - expected.rgb.pixels[k]);
    ASSERT_LE(change, config.max_skipped_colour_weight + 1e-6) << "value " << k;
    largest = std::max(largest, change);
  }
  EXPECT_GT(largest, 0.5 * config.max_skipped_colour_weight * (1 - colour[0]));
  EXPECT_EQ(exact_stats.coloured, exact_stats.composited);
  EXPECT_LT(skipping_stats.coloured, skipping_stats.composited);
  EXPECT_EQ(image.opacity, expected.opacity);
}

// PrepareForRendering bakes the finer grid rendering marches, once, until the field changes (a
// step, a checkpoint loaded, the parameters written), and only where the bake fits its budget.
TEST(FastModel, RenderingGridIsBakedOnceUntilTheFieldChanges) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = SmallGridConfig();
  config.occupancy.resolution = 16;
  config.render_occupancy_max_points = 1e12;
  FastModel model(config, &scene);
  auto baked = [&] { return &model.RenderOccupancy() != &model.occupancy(); };
  EXPECT_FALSE(baked());
  model.PrepareForRendering();
  ASSERT_TRUE(baked());
  const OccupancyGrid* grid = &model.RenderOccupancy();
  EXPECT_EQ(grid->config().resolution, 32);
  model.PrepareForRendering();
  EXPECT_EQ(&model.RenderOccupancy(), grid);  // not baked again
  model.Step();
  EXPECT_FALSE(baked());
  Checkpoint unbaked;  // saved with no grid baked for its field
  model.SaveState(&unbaked);
  EXPECT_FALSE(unbaked.Has("render.baked_grid"));
  EXPECT_TRUE(model.PrepareForRendering());
  EXPECT_FALSE(model.PrepareForRendering());  // baked already
  model.LoadState(unbaked);
  EXPECT_FALSE(baked());
  model.PrepareForRendering();
  model.params()[0] += 1.0f;
  EXPECT_FALSE(baked());
  EXPECT_NE(model.Describe().find("2x finer occupancy grid"), std::string::npos) << model.Describe();

  // Over the budget: renders march the training grid, and Describe says why.
  config.render_occupancy_max_points = 1e3;
  FastModel capped(config, &scene);
  capped.PrepareForRendering();
  EXPECT_EQ(&capped.RenderOccupancy(), &capped.occupancy());
  EXPECT_NE(capped.Describe().find("training occupancy grid"), std::string::npos) << capped.Describe();
}

// A baked rendering grid travels in the checkpoint: a model loading it renders exactly the same
// image without baking, while a model configured for another refinement ignores it and bakes its
// own. A cache that does not fit the grid is refused with an error naming it.
TEST(FastModel, BakedRenderingGridTravelsInTheCheckpoint) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = SmallGridConfig(14, 128);
  config.occupancy.resolution = 16;
  config.render_occupancy_max_points = 1e12;
  FastModel trained(config, &scene);
  for (int k = 0; k < 40; ++k) trained.Step();
  ASSERT_TRUE(trained.PrepareForRendering());
  Checkpoint state;
  trained.SaveState(&state);
  ASSERT_TRUE(state.Has("render.baked_grid"));
  const PreparedView& view = scene.views[scene.ViewsInSplit(Split::kTest)[0]];
  const RenderedImage expected = trained.Render(view.camera, view.world_from_cam);

  FastModel loaded(config, &scene);
  loaded.LoadState(state);
  ASSERT_NE(&loaded.RenderOccupancy(), &loaded.occupancy());
  EXPECT_EQ(loaded.RenderOccupancy().PackedOccupancy(), trained.RenderOccupancy().PackedOccupancy());
  EXPECT_EQ(loaded.RenderOccupancy().config().resolution, 32);
  EXPECT_FALSE(loaded.PrepareForRendering());  // nothing left to bake
  const RenderedImage image = loaded.Render(view.camera, view.world_from_cam);
  EXPECT_EQ(image.rgb.pixels, expected.rgb.pixels);
  EXPECT_EQ(image.opacity, expected.opacity);

  FastModelConfig finer = config;
  finer.render_occupancy_factor = 4;
  FastModel refined_otherwise(finer, &scene);
  refined_otherwise.LoadState(state);
  EXPECT_EQ(&refined_otherwise.RenderOccupancy(), &refined_otherwise.occupancy());
  EXPECT_TRUE(refined_otherwise.PrepareForRendering());
  EXPECT_EQ(refined_otherwise.RenderOccupancy().config().resolution, 64);

  Checkpoint truncated = state;
  std::string cache = state.Bytes("render.baked_grid");
  cache.pop_back();
  truncated.SetBytes("render.baked_grid", cache);
  EXPECT_INPUT_ERROR(loaded.LoadState(truncated), "baked rendering grid");
}

// A pixel's colour does not depend on which rays share its render, nor on the thread that renders
// it: windows of a view rendered on their own, several at once from a parallel loop (as the held-out
// estimate renders its SSIM cells), are exactly the full image's pixels.
TEST(FastModel, WindowsRenderedConcurrentlyAreTheFullImagesPixels) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = SmallGridConfig(14, 128);
  FastModel model(config, &scene);
  for (int k = 0; k < 40; ++k) model.Step();  // a field with structure, no longer uniform
  model.PrepareForRendering();
  const PreparedView& view = scene.views[scene.ViewsInSplit(Split::kTest)[0]];
  const RenderedImage full = model.Render(view.camera, view.world_from_cam);
  struct Window {
    int x0, y0, width, height;
  };
  std::vector<Window> windows;
  for (int y0 = 0; y0 + 34 <= view.camera.height; y0 += 23) {
    for (int x0 = 0; x0 + 34 <= view.camera.width; x0 += 29) windows.push_back({x0, y0, 34, 34});
  }
  windows.push_back({0, 0, view.camera.width, 3});
  std::vector<RenderedImage> rendered(windows.size());
#pragma omp parallel for schedule(dynamic)
  for (size_t w = 0; w < windows.size(); ++w) {
    PinholeCamera camera = view.camera;
    camera.width = windows[w].width;
    camera.height = windows[w].height;
    camera.cx -= windows[w].x0;
    camera.cy -= windows[w].y0;
    rendered[w] = model.Render(camera, view.world_from_cam);
  }
  int opaque = 0;
  for (size_t w = 0; w < windows.size(); ++w) {
    const Window& window = windows[w];
    for (int y = 0; y < window.height; ++y) {
      for (int x = 0; x < window.width; ++x) {
        const int p = (window.y0 + y) * view.camera.width + window.x0 + x, q = y * window.width + x;
        ASSERT_EQ(rendered[w].opacity[q], full.opacity[p]) << "window " << w << " pixel " << x << ", " << y;
        for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(rendered[w].rgb.pixels[3 * q + ch], full.rgb.pixels[3 * p + ch]);
        opaque += full.opacity[p] > 0.5f;
      }
    }
  }
  EXPECT_GT(opaque, 100);  // the windows see the object, not only background
}

// An occupancy grid with no occupied cell: rays march no sample, a training step still runs (every
// ray shows its background) and changes nothing it should not, and a render is all background.
TEST(FastModel, EmptyOccupancyGridThroughMarchStepAndRender) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = SmallGridConfig();
  FastModel model(config, &scene);
  Checkpoint state;
  model.SaveState(&state);
  const uint64_t n = config.occupancy.resolution;
  state.SetTensor("sampler.occupancy_density", {n, n, n}, std::vector<float>(n * n * n, 0.0f));
  model.LoadState(state);
  ASSERT_EQ(model.occupancy().OccupiedFraction(), 0.0);
  const PreparedView& view = scene.views[scene.ViewsInSplit(Split::kTest)[0]];
  std::vector<float> t(config.max_samples_per_ray);
  for (int y = 0; y < view.camera.height; y += 9) {
    for (int x = 0; x < view.camera.width; x += 9) {
      const Ray<float> ray = CastRay<float>(CameraRay(view.camera, view.world_from_cam, x, y, scene.space));
      ASSERT_EQ(MarchRay(ray, 0.5f, model.box(), model.occupancy(), config.max_samples_per_ray, t.data()), 0);
    }
  }
  const StepStats stats = model.Step();
  EXPECT_TRUE(stats.non_finite.empty()) << stats.non_finite;
  EXPECT_TRUE(std::isfinite(stats.loss));
  EXPECT_GT(stats.loss, 0.0);  // the object is not there to be seen
  EXPECT_EQ(model.step(), 1);
  const RenderedImage image = model.Render(view.camera, view.world_from_cam);
  for (size_t p = 0; p < image.opacity.size(); ++p) {
    ASSERT_EQ(image.opacity[p], 0.0f) << p;
    for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(image.rgb.pixels[3 * p + ch], 1.0f) << p;  // white background
  }
}

}  // namespace
}  // namespace nerf
