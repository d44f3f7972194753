#include "nerf/models/fast/fast_field.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "nerf/core/test_helpers.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/rendering/march_test_helpers.h"
#include "nerf/rendering/volume_rendering.h"

namespace nerf {
namespace {

FastFieldConfig TinyField() {
  FastFieldConfig config;
  config.grid.levels = 2;
  config.grid.features = 2;
  config.grid.log2_table_size = 6;
  config.grid.base_resolution = 2;
  config.grid.finest_resolution = 8;
  config.density_hidden = 8;
  config.density_outputs = 4;
  config.colour_hidden = 8;
  config.colour_hidden_layers = 1;
  return config;
}

TEST(FastField, SphericalHarmonicsKnownValuesAndDerivatives) {
  const double up[3] = {0, 0, 1};
  double sh[16];
  SphericalHarmonics4()(up, sh);
  EXPECT_NEAR(sh[0], 0.5 / std::sqrt(M_PI), 1e-15);
  EXPECT_NEAR(sh[2], std::sqrt(3 / (4 * M_PI)), 1e-15);
  EXPECT_NEAR(sh[6], std::sqrt(5 / (16 * M_PI)) * 2, 1e-14);
  EXPECT_EQ(sh[1], 0.0);
  ExpectJetMatchesNumericDiff<3, 16>(SphericalHarmonics4(), {0.48, -0.6, 0.64});
}

TEST(FastField, TruncatedExpStaysFinite) {
  double value;
  const double d = Derivative1(TruncatedExp(), 1e4, &value);
  EXPECT_EQ(value, std::exp(15.0));
  EXPECT_EQ(d, 0.0);
  EXPECT_DOUBLE_EQ(Derivative1(TruncatedExp(), 0.5), std::exp(0.5));
}

// A tiny field at random points and directions, with random output weights g: the loss
// sum_k raw_k g_k, and its reverse-mode gradient in double precision.
struct TinyFieldProblem {
  static constexpr int n = 5;
  FastFieldLayout layout{TinyField()};
  std::vector<float> positions, directions;
  std::vector<double> params, g, raw, grads;

  TinyFieldProblem() : positions(3 * n), directions(3 * n), g(4 * n), raw(4 * n) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> uniform(0, 1);
    for (float& p : positions) p = uniform(rng);
    for (int s = 0; s < n; ++s) {
      Eigen::Vector3f d(uniform(rng) - 0.5f, uniform(rng) - 0.5f, uniform(rng) - 0.5f);
      d.normalize();
      for (int k = 0; k < 3; ++k) directions[3 * s + k] = d[k];
    }
    std::vector<float> init(layout.n_params());
    InitializeFastField(layout, 4, init.data());
    params.assign(init.begin(), init.end());
    // Grid entries of ~1e-4 make the grid's influence tiny; enlarge them so it shows.
    for (size_t k = 0; k < layout.grid().n_params(); ++k) params[k] *= 3000;
    for (double& v : g) v = uniform(rng) - 0.5;
    FastField<double> field(layout);
    FastField<double>::Context ctx;
    grads.assign(params.size(), 0.0);
    field.Forward(params.data(), positions.data(), directions.data(), n, &ctx, raw.data());
    FastField<double>::Matrix d_features;
    field.Backward(params.data(), &ctx, g.data(), grads.data(), &d_features);
    layout.grid().Backward(positions.data(), n, d_features.data(), grads.data(), 0, 1);
  }

  template <typename Field, typename Params, typename Context>
  auto Loss(const Field& f, const Params& p, Context* c) const {
    using T = std::decay_t<decltype(p[0])>;
    std::vector<T> out(4 * n);
    f.Forward(p.data(), positions.data(), directions.data(), n, c, out.data());
    T loss = T(0);
    for (int k = 0; k < 4 * n; ++k) loss += out[k] * g[k];
    return loss;
  }
};

// Rendering's colour on demand: a density-only pass, then the colour MLP on a subset of the
// samples, gives exactly the rgb logits of a full pass for that subset, and leaves the others alone.
TEST(FastField, ColourOfASubsetEqualsTheFullPass) {
  const TinyFieldProblem problem;
  const int n = TinyFieldProblem::n;
  const std::vector<float>& positions = problem.positions;
  const std::vector<float>& directions = problem.directions;
  const std::vector<float> params(problem.params.begin(), problem.params.end());
  const FastFieldLayout& layout = problem.layout;
  FastField<float> field(layout);
  FastField<float>::Context full_ctx, ctx;
  std::vector<float> full(4 * n), raw(4 * n, -7.0f);
  field.Forward(params.data(), positions.data(), directions.data(), n, &full_ctx, full.data());
  field.Forward(params.data(), positions.data(), nullptr, n, &ctx, raw.data());
  const std::vector<int> subset = {1, 3, 4};
  std::vector<float> subset_directions;
  for (int s : subset) subset_directions.insert(subset_directions.end(), &directions[3 * s], &directions[3 * s + 3]);
  field.ForwardColourOf(params.data(), subset_directions.data(), subset.data(), subset.size(), &ctx, raw.data());
  for (int s = 0; s < n; ++s) {
    EXPECT_EQ(raw[4 * s + 3], full[4 * s + 3]) << "density of sample " << s;
    const bool in_subset = std::find(subset.begin(), subset.end(), s) != subset.end();
    for (int c = 0; c < 3; ++c) {
      if (in_subset) {
        EXPECT_NEAR(raw[4 * s + c], full[4 * s + c], 1e-6f) << "sample " << s << " channel " << c;
      } else {
        EXPECT_EQ(raw[4 * s + c], -7.0f) << "sample " << s << " was not asked for";
      }
    }
  }
}

// Whole field: reverse mode (MLP backward + hash scatter) against Jets over every parameter and
// against central differences.
TEST(FastField, BackwardMatchesJetsAndFiniteDifferences) {
  const TinyFieldProblem problem;
  const std::vector<double>& params = problem.params;
  const std::vector<double>& grads = problem.grads;
  constexpr int kChunk = 64;
  using Jet = ceres::Jet<double, kChunk>;
  FastField<Jet> jet_field(problem.layout);
  FastField<Jet>::Context jet_ctx;
  std::vector<Jet> jet_params(params.size());
  for (size_t first = 0; first < params.size(); first += kChunk) {
    for (size_t k = 0; k < params.size(); ++k) {
      jet_params[k] = Jet(params[k]);
      if (k >= first && k < first + kChunk) jet_params[k].v[k - first] = 1.0;
    }
    const Jet loss = problem.Loss(jet_field, jet_params, &jet_ctx);
    for (size_t k = first; k < std::min(params.size(), first + kChunk); ++k) {
      ASSERT_LT(RelativeError(grads[k], loss.v[k - first], 1e-12), 1e-9) << "parameter " << k;
    }
  }
  const double h = 1e-6;
  FastField<double> field(problem.layout);
  for (size_t k = 0; k < params.size(); k += 5) {
    std::vector<double> plus = params, minus = params;
    plus[k] += h;
    minus[k] -= h;
    FastField<double>::Context c;
    const double numeric = (problem.Loss(field, plus, &c) - problem.Loss(field, minus, &c)) / (2 * h);
    EXPECT_LT(RelativeError(grads[k], numeric, 1e-4), 1e-5) << "parameter " << k;
  }
}

// The float path that training and rendering run (nerf/networks/dense_kernels.h) against the checked
// double one: to float precision with fp32 products; with bf16 products (the default where the CPU
// multiplies bf16; the kernels are checked against their rounding definition in dense_kernels_test.cc) to the few
// 2^-8 relative roundings that a term of this tiny field's sums goes through.
TEST(FastField, FloatPathMatchesTheDoubleOne) {
  const TinyFieldProblem problem;
  const int n = TinyFieldProblem::n;
  for (const bool bf16 : {false, true}) {
    SCOPED_TRACE(bf16 ? "bf16 products" : "fp32 products");
    FastFieldConfig config_f = TinyField();
    config_f.mlp_precision = bf16 ? "bf16" : "fp32";
    const FastFieldLayout layout_f(config_f);
    const double output_tolerance = bf16 ? 3e-2 : 1e-5, grad_tolerance = bf16 ? 5e-2 : 1e-4;
    const double floor = bf16 ? 3e-2 : 1e-3;
    const std::vector<float> params_f(problem.params.begin(), problem.params.end());
    const std::vector<float> g_f(problem.g.begin(), problem.g.end());
    FastField<float> field_f(layout_f);
    FastField<float>::Context ctx_f;
    std::vector<float> raw_f(4 * n), grads_f(params_f.size(), 0.0f);
    field_f.Forward(params_f.data(), problem.positions.data(), problem.directions.data(), n, &ctx_f, raw_f.data());
    for (int k = 0; k < 4 * n; ++k) {
      EXPECT_LT(RelativeError(raw_f[k], problem.raw[k], floor), output_tolerance) << "output " << k;
    }
    FastField<float>::Matrix d_features_f;
    field_f.Backward(params_f.data(), &ctx_f, g_f.data(), grads_f.data(), &d_features_f);
    layout_f.grid().Backward(problem.positions.data(), n, d_features_f.data(), grads_f.data(), 0, 1);
    for (size_t k = 0; k < params_f.size(); ++k) {
      EXPECT_LT(RelativeError(grads_f[k], problem.grads[k], floor), grad_tolerance) << "parameter " << k;
    }
  }
}

// The occupancy grid only removes samples from the ray's fixed lattice: the kept samples have the
// same positions (bit for bit) as without the grid, so their values and gradients are those of the
// same samples composited alone.
TEST(OccupancyGrid, KeepsSamplesOnTheRayLatticeAndTheirGradients) {
  OccupancyGridConfig config;
  config.resolution = 8;
  SamplingBox box;
  box.step = 0.05f;
  OccupancyGrid full(config, box.min, box.max, box.step);
  OccupancyGrid sparse(config, box.min, box.max, box.step);
  // Empty the half-space x < 0 in the sparse grid.
  for (int z = 0; z < 8; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 4; ++x) sparse.density()[(z * 8 + y) * 8 + x] = 0.0f;
  sparse.RefreshOccupancy();
  Ray<float> ray;
  const float o[3] = {-1.5f, 0.1f, 0.2f}, d[3] = {1.0f, 0.05f, -0.1f};
  for (int k = 0; k < 3; ++k) {
    ray.origin[k] = o[k];
    ray.direction[k] = d[k];
    ray.viewdir[k] = d[k];
  }
  ray.near = 0.0f;
  ray.far = 10.0f;
  std::vector<float> t_full(1024), t_sparse(1024);
  const int n_full = MarchRay(ray, 0.3f, box, full, 1024, t_full.data());
  const int n_sparse = MarchRay(ray, 0.3f, box, sparse, 1024, t_sparse.data());
  ASSERT_GT(n_full, n_sparse);
  ASSERT_GT(n_sparse, 0);
  // Sparse samples are the tail of the full lattice (x >= 0).
  for (int s = 0; s < n_sparse; ++s) {
    EXPECT_EQ(t_sparse[s], t_full[n_full - n_sparse + s]) << s;
    EXPECT_GE(ray.origin[0] + t_sparse[s] * ray.direction[0], -1e-5f);
  }
  // Compositing: skipped samples of zero density leave the kept samples' gradients unchanged, up to
  // the (1 + 1e-10) factor each skipped sample applies to the transmittance.
  std::mt19937 rng(8);
  std::normal_distribution<double> normal;
  std::vector<double> raw(4 * n_full), z(t_full.begin(), t_full.begin() + n_full);
  for (double& v : raw) v = normal(rng);
  const int skipped = n_full - n_sparse;
  for (int s = 0; s < n_full; ++s) raw[4 * s + 3] = s < skipped ? 0.0 : std::abs(raw[4 * s + 3]) * 5;
  std::vector<double> deltas(n_full, box.step);
  const double g[3] = {0.3, -0.7, 0.2};
  CompositeContext<double> ctx_full, ctx_sparse;
  RayRenderOutput<double> out_full, out_sparse;
  std::vector<double> d_full(4 * n_full), d_sparse(4 * n_sparse);
  CompositeRayWithDeltas(raw.data(), z.data(), deltas.data(), n_full, static_cast<const double*>(nullptr), true,
                         &ctx_full, &out_full);
  CompositeRayBackward(raw.data(), static_cast<const double*>(nullptr), n_full, true, ctx_full, g, d_full.data());
  CompositeRayWithDeltas(raw.data() + 4 * skipped, z.data() + skipped, deltas.data(), n_sparse,
                         static_cast<const double*>(nullptr), true, &ctx_sparse, &out_sparse);
  CompositeRayBackward(raw.data() + 4 * skipped, static_cast<const double*>(nullptr), n_sparse, true, ctx_sparse, g,
                       d_sparse.data());
  const double tolerance = 2 * skipped * 1e-10;
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(out_full.rgb[c], out_sparse.rgb[c], tolerance);
  for (int k = 0; k < 4 * n_sparse; ++k) {
    EXPECT_NEAR(d_sparse[k], d_full[4 * skipped + k], tolerance * (1 + std::abs(d_sparse[k]))) << k;
  }
}

// MarchRay keeps exactly the ray's lattice points that lie in occupied cells, however large the
// empty blocks it jumps over (the grid's aligned blocks of 2^k cells per side): the
// reference is every lattice point in the box (an all-occupied grid), filtered cell by cell.
TEST(MarchRay, KeepsExactlyTheLatticePointsInOccupiedCells) {
  OccupancyGridConfig config;
  config.resolution = 64;
  SamplingBox box;
  box.step = 0.004f;
  OccupancyGrid all(config, box.min, box.max, box.step);
  OccupancyGrid sparse(config, box.min, box.max, box.step);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> cell(0, 63), radius(0, 4);
  std::fill(sparse.density().begin(), sparse.density().end(), 0.0f);
  std::vector<Eigen::Vector3f> centres;
  for (int blob = 0; blob < 12; ++blob) {
    const int cx = cell(rng), cy = cell(rng), cz = cell(rng), r = radius(rng);
    centres.push_back(Eigen::Vector3f(cx + 0.5f, cy + 0.5f, cz + 0.5f) / 32.0f - Eigen::Vector3f::Ones());
    for (int z = std::max(0, cz - r); z <= std::min(63, cz + r); ++z)
      for (int y = std::max(0, cy - r); y <= std::min(63, cy + r); ++y)
        for (int x = std::max(0, cx - r); x <= std::min(63, cx + r); ++x) sparse.density()[(z * 64 + y) * 64 + x] = 1e6f;
  }
  sparse.RefreshOccupancy();
  ASSERT_LT(sparse.OccupiedFraction(), 0.05);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  SparseMarchTally tally;
  for (int trial = 0; trial < 300; ++trial) {
    Ray<float> ray;
    // Half the rays aim at a blob, the others anywhere.
    const Eigen::Vector3f& target = centres[trial % centres.size()];
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = 1.6f * uniform(rng);
      ray.direction[k] = trial % 2 ? uniform(rng) : target[k] - ray.origin[k];
      ray.viewdir[k] = ray.direction[k];
    }
    ray.near = 0.0f;
    ray.far = 10.0f;
    const float jitter = 0.5f * (uniform(rng) + 1.0f);
    std::vector<float> t_all(4096), t_sparse(4096);
    const int n_all = MarchRay(ray, jitter, box, all, 4096, t_all.data());
    const int n_sparse = MarchRay(ray, jitter, box, sparse, 4096, t_sparse.data());
    std::vector<float> expected;
    for (int s = 0; s < n_all; ++s) {
      const float t = t_all[s];
      int c[3];
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        c[k] = static_cast<int>((ray.origin[k] + t * ray.direction[k] - box.min[k]) / (box.max[k] - box.min[k]) * 64);
        inside = inside && c[k] >= 0 && c[k] < 64;
      }
      if (inside && sparse.OccupiedCell(c[0], c[1], c[2])) expected.push_back(t);
    }
    // Every kept sample is a reference sample; one may be missed only where float rounding puts it
    // on a cell boundary.
    TallySparseMarch(
        expected, t_sparse.data(), n_sparse,
        [&](float t) {
          float nearest = 1;
          for (int k = 0; k < 3; ++k) {
            const float u = (ray.origin[k] + t * ray.direction[k] - box.min[k]) / (box.max[k] - box.min[k]) * 64;
            nearest = std::min(nearest, std::abs(u - std::round(u)));
          }
          return nearest;
        },
        trial, &tally);
  }
  ExpectSparseMarchAgrees(tally);
}

}  // namespace
}  // namespace nerf
