#include "nerf/networks/nerf_mlp.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

TEST(NerfMlp, PaperNetworkHasNerfPytorchParameterCount) {
  // nerf-pytorch's NeRF(D=8, W=256, input_ch=63, input_ch_views=27, skips=[4], use_viewdirs=True).
  const NerfMlpLayout layout{NerfMlpConfig()};
  EXPECT_EQ(layout.n_params(), 595844u);
  EXPECT_EQ(layout.trunk[5].in, 256 + 63);
  EXPECT_EQ(layout.views.in, 256 + 27);
  EXPECT_EQ(layout.views.out, 128);
  NerfMlpConfig no_views;
  no_views.use_viewdirs = false;
  EXPECT_EQ(NerfMlpLayout(no_views).output.out, 4);
}

TEST(NerfMlp, InitialisesLikePytorchLinear) {
  const NerfMlpLayout layout{NerfMlpConfig()};
  std::vector<float> params(layout.n_params());
  InitializeNerfMlp(layout, 7, params.data());
  const DenseLayerShape& first = layout.trunk[0];
  float max_abs = 0;
  double sum = 0;
  for (size_t k = 0; k < first.n_params(); ++k) {
    max_abs = std::max(max_abs, std::abs(params[first.offset + k]));
    sum += params[first.offset + k];
  }
  EXPECT_LE(max_abs, 1.0 / std::sqrt(63.0));
  EXPECT_GT(max_abs, 0.95 / std::sqrt(63.0));
  EXPECT_NEAR(sum / first.n_params(), 0.0, 0.01);
}

TEST(NerfMlp, RejectsBadConfigs) {
  NerfMlpConfig config;
  config.skips = {7};
  EXPECT_THROW(config.Check(), std::invalid_argument);
  config.skips = {};
  config.depth = 0;
  EXPECT_THROW(config.Check(), std::invalid_argument);
}

// Reverse-mode gradients of sum(c .* raw) against forward-mode Jets over every weight, and against
// central differences.
template <int kChunk>
void CheckMlpGradients(const NerfMlpConfig& config) {
  const NerfMlpLayout layout(config);
  const int batch = 5;
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  std::vector<double> params(layout.n_params());
  InitializeNerfMlp(layout, 11, params.data());
  Eigen::MatrixXd pts(config.input_dims, batch), views(config.input_view_dims, batch),
      weights(4, batch);
  pts = pts.unaryExpr([&](double) { return normal(rng); });
  views = views.unaryExpr([&](double) { return normal(rng); });
  weights = weights.unaryExpr([&](double) { return normal(rng); });

  NerfMlp<double> mlp(layout);
  NerfMlp<double>::Context ctx;
  Eigen::MatrixXd raw;
  mlp.Forward(params.data(), pts, views, &ctx, &raw);
  std::vector<double> grads(layout.n_params(), 0.0);
  mlp.Backward(params.data(), &ctx, weights, grads.data());

  // Forward mode, kChunk weights at a time.
  using Jet = ceres::Jet<double, kChunk>;
  using JetMatrix = Eigen::Matrix<Jet, Eigen::Dynamic, Eigen::Dynamic>;
  NerfMlp<Jet> jet_mlp(layout);
  typename NerfMlp<Jet>::Context jet_ctx;
  const JetMatrix jet_pts = pts.cast<Jet>(), jet_views = views.cast<Jet>();
  std::vector<Jet> jet_params(params.size());
  for (size_t first = 0; first < params.size(); first += kChunk) {
    for (size_t k = 0; k < params.size(); ++k) {
      jet_params[k] = Jet(params[k]);
      if (k >= first && k < first + kChunk) jet_params[k].v[k - first] = 1.0;
    }
    JetMatrix jet_raw;
    jet_mlp.Forward(jet_params.data(), jet_pts, jet_views, &jet_ctx, &jet_raw);
    Jet loss(0.0);
    for (int j = 0; j < batch; ++j) {
      for (int i = 0; i < 4; ++i) loss += jet_raw(i, j) * weights(i, j);
    }
    for (size_t k = first; k < std::min(params.size(), first + kChunk); ++k) {
      ASSERT_LT(RelativeError(grads[k], loss.v[k - first], 1e-12), 1e-9) << "parameter " << k;
    }
  }

  // Central differences on a subset of weights.
  const double h = 1e-6;
  for (size_t k = 0; k < params.size(); k += 7) {
    auto loss_at = [&](double value) {
      std::vector<double> p = params;
      p[k] = value;
      Eigen::MatrixXd out;
      NerfMlp<double>::Context c;
      mlp.Forward(p.data(), pts, views, &c, &out);
      return (out.array() * weights.array()).sum();
    };
    const double numeric = (loss_at(params[k] + h) - loss_at(params[k] - h)) / (2 * h);
    EXPECT_LT(RelativeError(grads[k], numeric, 1e-4), 1e-5) << "parameter " << k;
  }
}

TEST(NerfMlp, ReverseGradientsMatchJetsAndFiniteDifferences) {
  NerfMlpConfig config;
  config.depth = 3;
  config.width = 8;
  config.skips = {1};
  config.input_dims = 6;
  config.input_view_dims = 4;
  CheckMlpGradients<32>(config);
  config.use_viewdirs = false;
  CheckMlpGradients<32>(config);
}

}  // namespace
}  // namespace nerf
