#include "nerf/encodings/hash_grid.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "nerf/core/jet_eval.h"
#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

HashGridConfig SmallGrid() {
  HashGridConfig config;
  config.levels = 3;
  config.features = 2;
  config.log2_table_size = 8;
  config.base_resolution = 4;
  config.finest_resolution = 16;
  return config;
}

TEST(HashGrid, PaperConfigurationLayout) {
  HashGridConfig paper;
  paper.log2_table_size = 19;
  const HashGrid grid{paper};
  EXPECT_DOUBLE_EQ(grid.resolution(0), 16.0);
  EXPECT_NEAR(grid.resolution(15), 2048.0, 1e-9);
  EXPECT_EQ(grid.level_entries(0), 17u * 17 * 17);  // dense
  EXPECT_EQ(grid.level_entries(15), 1u << 19);      // hashed
  EXPECT_EQ(grid.config().output_dims(), 32);
}

TEST(HashGrid, TrilinearWeightsSumToOneAndDifferentiate) {
  const float f[3] = {0.2f, 0.7f, 0.4f};
  float w[8];
  TrilinearWeights()(f, w);
  float sum = 0;
  for (float v : w) sum += v;
  EXPECT_NEAR(sum, 1.0f, 1e-6);
  EXPECT_NEAR(w[7], 0.2f * 0.7f * 0.4f, 1e-7);
  ExpectJetMatchesNumericDiff<3, 8>(TrilinearWeights(), {0.2, 0.7, 0.4});
}

TEST(HashGrid, InterpolatesALinearFieldExactlyOnDenseLevels) {
  HashGridConfig config = SmallGrid();
  config.levels = 1;
  config.features = 1;
  const HashGrid grid(config);
  std::vector<double> params(grid.n_params());
  const int n = 5;  // vertices per axis at resolution 4
  for (int z = 0; z < n; ++z) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) params[x + n * (y + n * z)] = 0.5 + 1.0 * x - 2.0 * y + 0.25 * z;
    }
  }
  const float p[3] = {0.33f, 0.71f, 0.05f};
  double value;
  grid.Forward(params.data(), p, 1, &value);
  EXPECT_NEAR(value, 0.5 + 4 * (1.0 * p[0] - 2.0 * p[1] + 0.25 * p[2]), 1e-5);
}

// The float path (both features of an entry in one 8-byte load) against the encoding's definition,
// evaluated here in double: a dense and two hashed levels, positions on the box's faces, and sample
// counts from one to several blocks (the next block's corners are computed while one is read).
void ExpectFloatForwardMatchesTheDefinition(int n) {
  SCOPED_TRACE(n);
  const HashGrid grid(SmallGrid());
  const int dims = grid.config().output_dims();
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::vector<float> positions(3 * n), params(grid.n_params()), features(dims * n);
  for (float& p : positions) p = uniform(rng);
  for (int k = 0; k < 3; ++k) positions[3 * 7 + k] = 1.0f, positions[3 * 8 + k] = 0.0f;
  for (float& v : params) v = uniform(rng) - 0.5f;
  grid.Forward(params.data(), positions.data(), n, features.data());

  int dense_levels = 0;
  for (int l = 0; l < grid.config().levels; ++l) {
    const double scale = grid.resolution(l);
    const uint32_t vertices = static_cast<uint32_t>(std::ceil(scale)) + 1;
    const bool dense = grid.level_entries(l) == size_t{vertices} * vertices * vertices;
    dense_levels += dense;
    for (int s = 0; s < n; ++s) {
      uint32_t cell[3];
      float frac[3];
      for (int k = 0; k < 3; ++k) {
        const float p = positions[3 * s + k] * static_cast<float>(scale);  // the grid's float positions
        cell[k] = static_cast<uint32_t>(std::floor(p));
        frac[k] = p - std::floor(p);
      }
      float w[8];
      TrilinearWeights()(frac, w);
      double expected[2] = {0, 0};
      for (int c = 0; c < 8; ++c) {
        uint32_t v[3];
        for (int k = 0; k < 3; ++k) v[k] = cell[k] + ((c >> k) & 1);
        const size_t entry =
            dense ? std::min(v[0], vertices - 1) +
                        vertices * (std::min(v[1], vertices - 1) + vertices * std::min(v[2], vertices - 1))
                  : (v[0] ^ (v[1] * 2654435761u) ^ (v[2] * 805459861u)) & (grid.level_entries(l) - 1);
        for (int f = 0; f < 2; ++f) expected[f] += w[c] * double{params[grid.level_offset(l) + 2 * entry + f]};
      }
      for (int f = 0; f < 2; ++f) {
        ASSERT_NEAR(features[s * dims + 2 * l + f], expected[f], 1e-6) << "sample " << s << " level " << l;
      }
    }
  }
  EXPECT_EQ(dense_levels, 1);
}

TEST(HashGrid, FloatForwardMatchesTheDefinition) {
  for (const int n : {9, 256, 300, 777}) ExpectFloatForwardMatchesTheDefinition(n);
}

// Positions outside [0, 1] read the cube's face and NaN reads 0, both in the 16-sample blocks and
// in the samples left over after them: 35 samples, each bad one beside its clamped twin.
TEST(HashGrid, ClampsPositionsOutsideTheUnitCubeAndNaNToIt) {
  const HashGrid grid(SmallGrid());
  const int dims = grid.config().output_dims();
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float bad[] = {-0.5f, 1.5f, nan, inf, -inf, 0.3f, -1e-30f};
  const float clamped[] = {0.0f, 1.0f, 0.0f, 1.0f, 0.0f, 0.3f, 0.0f};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::vector<float> params(grid.n_params());
  for (float& v : params) v = uniform(rng) - 0.5f;
  const int n = 35;
  std::vector<float> positions(3 * n), twins(3 * n);
  for (int i = 0; i < 3 * n; ++i) {
    const int pick = (i * 5 + i / 7) % 7;
    positions[i] = bad[pick];
    twins[i] = clamped[pick];
  }
  std::vector<float> features(dims * n), expected(dims * n);
  grid.Forward(params.data(), positions.data(), n, features.data());
  grid.Forward(params.data(), twins.data(), n, expected.data());
  for (int i = 0; i < dims * n; ++i) {
    ASSERT_EQ(features[i], expected[i]) << "sample " << i / dims << ", feature " << i % dims;
  }
}

TEST(HashGrid, BackwardMatchesJetsAndSplitsByLevel) {
  const HashGrid grid(SmallGrid());
  const int n = 6, dims = grid.config().output_dims();
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::vector<float> positions(3 * n);
  for (float& p : positions) p = uniform(rng);
  std::vector<double> params(grid.n_params()), g(dims * n);
  for (double& v : params) v = uniform(rng) - 0.5;
  for (double& v : g) v = uniform(rng) - 0.5;

  std::vector<double> grads(grid.n_params(), 0.0), split(grid.n_params(), 0.0);
  grid.Backward(positions.data(), n, g.data(), grads.data(), 0, 1);
  grid.Backward(positions.data(), n, g.data(), split.data(), 0, 2);
  grid.Backward(positions.data(), n, g.data(), split.data(), 1, 2);
  EXPECT_EQ(grads, split);

  constexpr int kChunk = 64;
  using Jet = ceres::Jet<double, kChunk>;
  std::vector<Jet> jet_params(params.size()), features(dims * n);
  for (size_t first = 0; first < params.size(); first += kChunk) {
    for (size_t k = 0; k < params.size(); ++k) {
      jet_params[k] = Jet(params[k]);
      if (k >= first && k < first + kChunk) jet_params[k].v[k - first] = 1.0;
    }
    grid.Forward(jet_params.data(), positions.data(), n, features.data());
    Jet loss(0.0);
    for (int k = 0; k < dims * n; ++k) loss += features[k] * g[k];
    for (size_t k = first; k < std::min(params.size(), first + kChunk); ++k) {
      ASSERT_NEAR(grads[k], loss.v[k - first], 1e-12 + 1e-9 * std::abs(grads[k])) << "entry " << k;
    }
  }
}

// The float scatter (F = 2, SIMD pairs) against the double path, on rays of small steps (runs of
// samples in one cell at the coarse levels, none at the fine ones), some clamped onto the grid's
// far faces (where a dense level's corners share entries).
TEST(HashGrid, FloatScatterMatchesTheDoublePathAlongRays) {
  HashGridConfig config = SmallGrid();
  config.levels = 4;
  config.finest_resolution = 256;
  const HashGrid grid(config);
  const int dims = config.output_dims();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::vector<float> positions;
  for (int ray = 0; ray < 12; ++ray) {
    float p[3], d[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = uniform(rng);
      d[k] = (uniform(rng) - 0.5f) * 0.02f;
    }
    for (int s = 0; s < 300; ++s) {  // rays past a face are clamped onto it
      for (int k = 0; k < 3; ++k) positions.push_back(p[k] + s * d[k]);
    }
  }
  const size_t n = positions.size() / 3;
  std::vector<float> g(dims * n);
  for (float& v : g) v = uniform(rng) - 0.5f;
  const std::vector<double> g_double(g.begin(), g.end());
  std::vector<float> grads(grid.n_params(), 0.0f);
  std::vector<double> expected(grid.n_params(), 0.0);
  grid.Backward(positions.data(), n, g.data(), grads.data(), 0, 1);
  grid.Backward(positions.data(), n, g_double.data(), expected.data(), 0, 1);
  double largest = 0;
  for (double v : expected) largest = std::max(largest, std::abs(v));
  for (size_t k = 0; k < expected.size(); ++k) {
    ASSERT_NEAR(grads[k], expected[k], 1e-5 * largest) << "entry " << k;
  }
  EXPECT_GT(largest, 10.0);  // a coarse entry summed over many samples
}

// HashGrid::PositionBackward against (a) the Jet derivative of TrilinearWeights, contracted with
// the corner entries by hand, and (b) central differences of the double forward.
TEST(HashGrid, PositionBackwardMatchesJetsAndCentralDifferences) {
  HashGridConfig config;
  config.levels = 3;
  config.features = 2;
  config.log2_table_size = 8;  // level 2 is hashed
  config.base_resolution = 3;
  config.finest_resolution = 12;
  const HashGrid grid(config);
  std::vector<double> params(grid.n_params());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (double& v : params) v = uniform(rng);
  const int n = 20, dims = config.output_dims();
  std::vector<float> positions(3 * n);
  for (float& x : positions) x = static_cast<float>(0.05 + 0.9 * (uniform(rng) * 0.5 + 0.5));
  std::vector<double> d_features(dims * n);
  for (double& v : d_features) v = uniform(rng);
  std::vector<double> d_positions(3 * n, 0.0);
  grid.PositionBackward(params.data(), positions.data(), n, d_features.data(), d_positions.data());

  // (a) Jets of TrilinearWeights, per level, with the corner entries from BlockCorners.
  for (int s = 0; s < n; ++s) {
    double expected[3] = {0, 0, 0};
    for (int l = 0; l < config.levels; ++l) {
      uint32_t index[HashGrid::kBlock * 8];
      float weight[HashGrid::kBlock * 8], frac[3 * HashGrid::kBlock];
      grid.BlockCorners(&positions[3 * s], 1, l, index, weight, frac);
      const double f[3] = {frac[0], frac[HashGrid::kBlock], frac[2 * HashGrid::kBlock]};
      double w[8], dw[8 * 3];
      EvaluateWithJacobian<3, 8>(TrilinearWeights(), f, w, dw);
      for (int c = 0; c < 8; ++c) {
        double dot = 0;
        for (int j = 0; j < 2; ++j) dot += d_features[s * dims + 2 * l + j] * params[index[c * HashGrid::kBlock] + j];
        for (int k = 0; k < 3; ++k) expected[k] += dot * dw[c * 3 + k] * grid.resolution(l);
      }
    }
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d_positions[3 * s + k], expected[k], 1e-5 * (1 + std::abs(expected[k])));
  }
  // (b) Central differences of sum(d_features . features) in the positions (float positions, so
  // a step of 1e-3: cells are 1/12 wide, and the test positions keep off their faces or not, the
  // interpolation is smooth inside a cell).
  auto objective = [&](const std::vector<float>& x, int s) {
    std::vector<double> features(dims);
    grid.Forward(params.data(), &x[3 * s], 1, features.data());
    double sum = 0;
    for (int d = 0; d < dims; ++d) sum += d_features[s * dims + d] * features[d];
    return sum;
  };
  int compared = 0;
  for (int s = 0; s < n; ++s) {
    for (int k = 0; k < 3; ++k) {
      const float h = 1e-3f;
      std::vector<float> plus = positions, minus = positions;
      plus[3 * s + k] += h;
      minus[3 * s + k] -= h;
      // Skip coordinates whose step crosses a cell face at some level (the interpolant has a kink there).
      bool crosses = false;
      for (int l = 0; l < config.levels; ++l) {
        crosses |= std::floor(plus[3 * s + k] * grid.resolution(l)) != std::floor(minus[3 * s + k] * grid.resolution(l));
      }
      if (crosses) continue;
      const double numeric = (objective(plus, s) - objective(minus, s)) / (plus[3 * s + k] - minus[3 * s + k]);
      EXPECT_NEAR(d_positions[3 * s + k], numeric, 1e-3 * (1 + std::abs(numeric))) << "sample " << s << " axis " << k;
      ++compared;
    }
  }
  EXPECT_GT(compared, 20);
}

}  // namespace
}  // namespace nerf
