#include "nerf/models/seed/nerf_renderer.h"

#include <ceres/jet.h>
#include <omp.h>
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "nerf/core/test_helpers.h"
#include "nerf/models/seed/render_image.h"

namespace nerf {
namespace {

NerfModelConfig TinyNerf(int n_importance) {
  NerfModelConfig config;
  config.position = {2, true, true, 3};
  config.direction = {1, true, true, 3};
  config.depth = config.depth_fine = 2;
  config.width = config.width_fine = 8;
  config.skips = {0};
  config.n_samples = 5;
  config.n_importance = n_importance;
  config.raw_noise_std = 0.5;
  config.white_background = true;
  return config;
}

enum class Space { kBox, kNdc, kContracted };

std::vector<Ray<double>> SomeRays(Space kind) {
  PinholeCamera camera{16, 12, 14.0, 14.0, 8.0, 6.0};
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 3>(0, 0) = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  world_from_cam.block<3, 1>(0, 3) << 0.1, -0.2, 0.3;
  RaySpace space;
  if (kind == Space::kNdc) {
    space = {true, 0.0, 1.0, 16, 12, 14.0, 14.0, 1.0};
  } else if (kind == Space::kContracted) {
    // From inside the unit cube out to infinity: samples inside and beyond it.
    space.contracted = true;
    space.near = 0.05;
    space.far = std::numeric_limits<double>::infinity();
  } else {
    space.near = 0.5;
    space.far = 2.5;
  }
  return {CameraRay(camera, world_from_cam, 3, 4, space), CameraRay(camera, world_from_cam, 12, 9, space),
          CameraRay(camera, world_from_cam, 8, 6, space)};
}

// Loss = sum over rays and passes of sum_c g_c rgb_c, with fixed per-ray weights g.
template <typename T>
T Loss(const NerfRenderer<T>& renderer, const std::vector<T>& params,
       const std::vector<Ray<double>>& rays, std::vector<double>* g) {
  std::vector<Ray<T>> cast;
  for (const Ray<double>& ray : rays) cast.push_back(CastRay<T>(ray));
  std::vector<uint64_t> ids = {10, 11, 12};
  typename NerfRenderer<T>::Workspace ws;
  std::vector<RayRenderOutput<T>> coarse(rays.size()), fine(rays.size());
  renderer.Forward(params.data(), cast.data(), rays.size(), ids.data(), 42, RenderMode{true, true},
                   &ws, coarse.data(), renderer.has_fine() ? fine.data() : nullptr);
  T loss = T(0);
  for (size_t r = 0; r < rays.size(); ++r) {
    for (int c = 0; c < 3; ++c) {
      loss += coarse[r].rgb[c] * T((*g)[3 * r + c]);
      if (renderer.has_fine()) loss += fine[r].rgb[c] * T((*g)[3 * rays.size() + 3 * r + c]);
    }
  }
  return loss;
}

void CheckWholeNerfGradients(int n_importance, Space space, bool check_finite_differences) {
  SCOPED_TRACE(testing::Message() << "n_importance " << n_importance << " space " << static_cast<int>(space));
  NerfModelConfig config = TinyNerf(n_importance);
  config.contract = space == Space::kContracted;
  const std::vector<Ray<double>> rays = SomeRays(space);
  std::mt19937 rng(2);
  std::normal_distribution<double> normal;
  std::vector<double> g(6 * rays.size());
  for (double& v : g) v = normal(rng);

  NerfRenderer<double> renderer(config);
  std::vector<double> params(renderer.n_params());
  renderer.Initialize(5, params.data());
  // Reverse mode, as training runs it.
  NerfRenderer<double>::Workspace ws;
  std::vector<RayRenderOutput<double>> coarse(rays.size()), fine(rays.size());
  std::vector<uint64_t> ids = {10, 11, 12};
  renderer.Forward(params.data(), rays.data(), rays.size(), ids.data(), 42, RenderMode{true, true},
                   &ws, coarse.data(), renderer.has_fine() ? fine.data() : nullptr);
  std::vector<double> grads(params.size(), 0.0);
  renderer.Backward(params.data(), &ws, g.data(), g.data() + 3 * rays.size(), grads.data());

  // Forward mode over every weight, 32 at a time: the same graph evaluated on Jets.
  constexpr int kChunk = 32;
  using Jet = ceres::Jet<double, kChunk>;
  NerfRenderer<Jet> jet_renderer(config);
  std::vector<Jet> jet_params(params.size());
  for (size_t first = 0; first < params.size(); first += kChunk) {
    for (size_t k = 0; k < params.size(); ++k) {
      jet_params[k] = Jet(params[k]);
      if (k >= first && k < first + kChunk) jet_params[k].v[k - first] = 1.0;
    }
    const Jet loss = Loss(jet_renderer, jet_params, rays, &g);
    for (size_t k = first; k < std::min(params.size(), first + kChunk); ++k) {
      ASSERT_LT(RelativeError(grads[k], loss.v[k - first], 1e-12), 1e-9) << "parameter " << k;
    }
  }
  if (!check_finite_differences) return;
  // Central differences (coarse only: with a fine pass the sample depths move with the weights,
  // which NeRF's gradient deliberately ignores).
  const double h = 1e-6;
  int checked = 0;
  for (size_t k = 0; k < params.size(); ++k) {
    std::vector<double> plus = params, minus = params;
    plus[k] += h;
    minus[k] -= h;
    const double numeric = (Loss(renderer, plus, rays, &g) - Loss(renderer, minus, rays, &g)) / (2 * h);
    // Central differences carry ~eps |L| / h = 1e-10 of rounding: relative 1e-5 above 1e-4, else
    // 1e-9 absolute.
    EXPECT_LT(RelativeError(grads[k], numeric, 1e-4), 1e-5) << "parameter " << k;
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(params.size()));
}

TEST(NerfRenderer, WholeTinyNerfGradientsMatchJetsAndFiniteDifferences) {
  for (Space space : {Space::kBox, Space::kNdc, Space::kContracted}) {
    CheckWholeNerfGradients(/*n_importance=*/0, space, /*check_finite_differences=*/true);
    CheckWholeNerfGradients(/*n_importance=*/4, space, /*check_finite_differences=*/false);
  }
}

// A rendered image is the same bit for bit whatever the number of threads that render it (each
// ray's random numbers come from its own stream).
TEST(NerfRenderer, RenderedImageDoesNotDependOnTheThreadCount) {
  const NerfModelConfig config = TinyNerf(4);
  NerfRenderer<float> renderer(config);
  std::vector<float> params(renderer.n_params());
  renderer.Initialize(5, params.data());
  const PinholeCamera camera{23, 17, 20.0, 20.0, 11.5, 8.5};
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 1>(0, 3) << 0.1, -0.2, 1.5;
  RaySpace space;
  space.near = 0.5;
  space.far = 2.5;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const RenderedImage one = RenderImage(renderer, params.data(), camera, world_from_cam, space, 8);
  omp_set_num_threads(std::max(2, threads));
  const RenderedImage many = RenderImage(renderer, params.data(), camera, world_from_cam, space, 8);
  omp_set_num_threads(threads);
  ASSERT_EQ(one.rgb.pixels.size(), many.rgb.pixels.size());
  for (size_t k = 0; k < one.rgb.pixels.size(); ++k) ASSERT_EQ(one.rgb.pixels[k], many.rgb.pixels[k]) << k;
  for (size_t k = 0; k < one.depth.size(); ++k) ASSERT_EQ(one.depth[k], many.depth[k]) << k;
}

TEST(NerfRenderer, RenderIsDeterministicForASeed) {
  const NerfModelConfig config = TinyNerf(4);
  NerfRenderer<float> renderer(config);
  std::vector<float> params(renderer.n_params());
  renderer.Initialize(5, params.data());
  std::vector<Ray<float>> rays;
  for (const Ray<double>& ray : SomeRays(Space::kBox)) rays.push_back(CastRay<float>(ray));
  std::vector<uint64_t> ids = {1, 2, 3};
  float first[3][3];
  for (int run = 0; run < 2; ++run) {
    NerfRenderer<float>::Workspace ws;
    std::vector<RayRenderOutput<float>> coarse(3), fine(3);
    renderer.Forward(params.data(), rays.data(), 3, ids.data(), 9, RenderMode{true, true}, &ws,
                     coarse.data(), fine.data());
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        if (run == 0) first[r][c] = fine[r].rgb[c];
        else EXPECT_EQ(first[r][c], fine[r].rgb[c]);
      }
    }
  }
}

}  // namespace
}  // namespace nerf
