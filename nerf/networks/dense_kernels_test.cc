#include "nerf/networks/dense_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "nerf/networks/dense_layer.h"

namespace nerf {
namespace {

using MatrixD = Eigen::MatrixXd;

// The fp32 kernels against DenseLayer<double> (the Jet-checked definition) on shapes that cover
// full and partial 16-row tiles, panels above 64 rows, and sample counts that are not multiples of
// the register tile.
struct Shape {
  int out, in;
  size_t n;
};
// The AMX kernels (batches of 32 samples and more) work in passes of 2048 samples, in tiles of 16
// samples and 16 rows; 2111 samples end in a partial pass and a partial tile.
const Shape kShapes[] = {{64, 32, 4096}, {64, 64, 23}, {16, 64, 100}, {3, 64, 37}, {17, 5, 11},
                         {70, 9, 6},     {1, 1, 1},    {48, 33, 16},  {64, 64, 2111}};

struct Data {
  std::vector<float> params, x, d_y, post;
  MatrixD params_d, x_d, d_y_d, post_d;
};

Data RandomData(const Shape& s, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(-1, 1);
  Data d;
  auto fill = [&](size_t count, std::vector<float>* v, MatrixD* m, int rows) {
    v->resize(count);
    for (float& e : *v) e = uniform(rng);
    *m = Eigen::Map<const Eigen::MatrixXf>(v->data(), rows, count / rows).cast<double>();
  };
  fill(static_cast<size_t>(s.out) * s.in + s.out, &d.params, &d.params_d, 1);
  fill(s.in * s.n, &d.x, &d.x_d, s.in);
  fill(s.out * s.n, &d.d_y, &d.d_y_d, s.out);
  fill(s.in * s.n, &d.post, &d.post_d, s.in);
  for (size_t k = 0; k < d.post.size(); k += 3) d.post[k] = d.post_d(k % s.in, k / s.in) = 0;  // ReLU zeros
  return d;
}

MatrixD AsMatrix(const std::vector<float>& v, int rows) {
  return Eigen::Map<const Eigen::MatrixXf>(v.data(), rows, v.size() / rows).cast<double>();
}

void ExpectClose(const float* got, const MatrixD& want, int k_inner) {
  const double tolerance = 1e-6 * k_inner + 1e-6;
  for (Eigen::Index j = 0; j < want.cols(); ++j) {
    for (Eigen::Index i = 0; i < want.rows(); ++i) {
      ASSERT_NEAR(got[j * want.rows() + i], want(i, j), tolerance) << "at (" << i << ", " << j << ")";
    }
  }
}

TEST(DenseKernels, ForwardMatchesTheLayerDefinition) {
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(testing::Message() << s.out << "x" << s.in << ", n = " << s.n);
    const Data d = RandomData(s, 1);
    const DenseLayerShape shape{s.in, s.out, 0};
    MatrixD want(s.out, s.n);
    DenseLayer<double>::Forward(d.params_d.data(), shape, d.x_d, want);
    std::vector<float> y(s.out * s.n, -7.0f);
    const float* W = d.params.data();
    const float* b = W + static_cast<size_t>(s.out) * s.in;
    DenseApply(W, b, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kNone, nullptr, y.data());
    ExpectClose(y.data(), want, s.in);
    DenseApply(W, b, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kRelu, nullptr, y.data());
    DenseLayer<double>::ReluInPlace(want);
    ExpectClose(y.data(), want, s.in);
  }
}

TEST(DenseKernels, InputGradMatchesTheLayerDefinition) {
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(testing::Message() << s.out << "x" << s.in << ", n = " << s.n);
    const Data d = RandomData(s, 2);
    const DenseLayerShape shape{s.in, s.out, 0};
    MatrixD want(s.in, s.n);
    DenseLayer<double>::InputGrad(d.params_d.data(), shape, d.d_y_d, want);
    std::vector<float> d_x(s.in * s.n, -7.0f);
    DenseInputGrad(d.params.data(), s.out, s.in, d.d_y.data(), s.n, nullptr, d_x.data());
    ExpectClose(d_x.data(), want, s.out);
    DenseInputGrad(d.params.data(), s.out, s.in, d.d_y.data(), s.n, d.post.data(), d_x.data());
    DenseLayer<double>::ReluBackwardInPlace(d.post_d, want);
    ExpectClose(d_x.data(), want, s.out);
  }
}

// The fp32 weight and bias gradients of shape s against the definition's, from nonzero gradients
// (the kernels accumulate).
void ExpectParamGradOfTheLayerDefinition(const Shape& s, uint32_t seed) {
  SCOPED_TRACE(testing::Message() << s.out << "x" << s.in << ", n = " << s.n);
  const Data d = RandomData(s, seed);
  const DenseLayerShape shape{s.in, s.out, 0};
  MatrixD want = d.params_d;
  DenseLayer<double>::AccumulateParamGrad(shape, d.x_d, d.d_y_d, want.data());
  std::vector<float> grads = d.params;
  DenseAccumulateParamGrad(d.d_y.data(), s.out, d.x.data(), s.in, s.n, grads.data(),
                           grads.data() + static_cast<size_t>(s.out) * s.in);
  ExpectClose(grads.data(), want, static_cast<int>(s.n));
}

TEST(DenseKernels, ParamGradAccumulatesTheLayerDefinition) {
  for (const Shape& s : kShapes) ExpectParamGradOfTheLayerDefinition(s, 3);
}

// The fp32 weight gradient works in passes of 256 samples and, per panel of rows, in tiles of
// columns (16 for one 16-row tile, 10, 7 and 5 for two, three and four), the columns left over in
// one narrower tile, and panels whose rows do not fill their tiles from a zero-padded copy: every
// leftover count for every tile height, in batches that end inside a pass.
TEST(DenseKernels, ParamGradCoversEveryTileHeightAndLeftoverColumnCount) {
  for (int out : {16, 20, 32, 40, 48, 64, 75}) {
    for (int in = 1; in <= 17; ++in) ExpectParamGradOfTheLayerDefinition({out, in, 300}, 4);
  }
}

// Layers with at most 4 outputs, and the weight gradients of layers with at most 16, run on the
// narrow kernels (dense_kernels_narrow.h) where the inputs fill 1-4 whole vectors: every row count
// and vector count, sample counts that end inside a 16-sample group and inside a 512-sample pass
// of the weight gradient, and every epilogue, against the definition.
TEST(DenseKernels, NarrowLayersMatchTheLayerDefinition) {
  for (int out = 1; out <= 16; ++out) {
    for (int in : {16, 32, 48, 64}) {
      for (size_t n : {size_t{1}, size_t{16}, size_t{37}, size_t{1100}}) {
        const Shape s{out, in, n};
        SCOPED_TRACE(testing::Message() << s.out << "x" << s.in << ", n = " << s.n);
        const Data d = RandomData(s, 5);
        const DenseLayerShape shape{s.in, s.out, 0};
        const float* W = d.params.data();
        const float* b = W + static_cast<size_t>(s.out) * s.in;
        MatrixD want(s.out, s.n);
        DenseLayer<double>::Forward(d.params_d.data(), shape, d.x_d, want);
        std::vector<float> y(s.out * s.n, -7.0f);
        DenseApply(W, b, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kNone, nullptr, y.data());
        ExpectClose(y.data(), want, s.in);
        DenseApply(W, b, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kRelu, nullptr, y.data());
        DenseLayer<double>::ReluInPlace(want);
        ExpectClose(y.data(), want, s.in);
        // kReluMask on a product with out rows: the input gradient of a layer with out inputs.
        std::vector<float> post(d.post.begin(), d.post.begin() + s.out * s.n);
        const MatrixD post_d = AsMatrix(post, s.out);
        DenseApply(W, nullptr, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kReluMask, post.data(), y.data());
        want = AsMatrix(std::vector<float>(W, b), s.out) * d.x_d;
        DenseLayer<double>::ReluBackwardInPlace(post_d, want);
        ExpectClose(y.data(), want, s.in);
        ExpectParamGradOfTheLayerDefinition(s, 6);
      }
    }
  }
}

TEST(DenseKernels, RoundToBf16RoundsToNearestEven) {
  EXPECT_EQ(RoundToBf16(1.0f), 1.0f);
  EXPECT_EQ(RoundToBf16(-2.5f), -2.5f);                                  // representable
  EXPECT_EQ(RoundToBf16(1.0f + 0x1p-8f), 1.0f);                          // tie: to the even 1
  EXPECT_EQ(RoundToBf16(1.0f + 3 * 0x1p-8f), 1.0f + 0x1p-6f);            // tie: to the even neighbour
  EXPECT_EQ(RoundToBf16(1.0f + 0x1p-8f + 0x1p-20f), 1.0f + 0x1p-7f);     // above the tie
  EXPECT_EQ(RoundToBf16(std::numeric_limits<float>::infinity()), std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(RoundToBf16(std::numeric_limits<float>::quiet_NaN())));
}

// kBf16's definition: the factors of each product rounded to bf16, sums (and the bias) in fp32.
// The double reference computes exactly that from rounded copies, so the kernels must agree to fp32
// summation error, whether they run on vdpbf16ps or on the fallback.
std::vector<float> RoundedToBf16(const std::vector<float>& v) {
  std::vector<float> out(v.size());
  for (size_t k = 0; k < v.size(); ++k) out[k] = RoundToBf16(v[k]);
  return out;
}

void ExpectBf16ProductsMatchTheLayerDefinition() {
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(testing::Message() << s.out << "x" << s.in << ", n = " << s.n);
    const Data d = RandomData(s, 4);
    const DenseLayerShape shape{s.in, s.out, 0};
    const size_t n_weights = static_cast<size_t>(s.out) * s.in;
    // Rounded weights, exact bias.
    std::vector<float> params_r = RoundedToBf16(d.params);
    std::copy(d.params.begin() + n_weights, d.params.end(), params_r.begin() + n_weights);
    const MatrixD params_r_d = AsMatrix(params_r, 1), x_r_d = AsMatrix(RoundedToBf16(d.x), s.in),
                  d_y_r_d = AsMatrix(RoundedToBf16(d.d_y), s.out);
    const float* W = d.params.data();
    const float* b = W + n_weights;

    MatrixD want(s.out, s.n);
    DenseLayer<double>::Forward(params_r_d.data(), shape, x_r_d, want);
    DenseLayer<double>::ReluInPlace(want);
    std::vector<float> y(s.out * s.n, -7.0f);
    DenseApply(W, b, s.out, s.in, d.x.data(), s.n, DenseEpilogue::kRelu, nullptr, y.data(), DensePrecision::kBf16);
    ExpectClose(y.data(), want, s.in);

    MatrixD want_dx(s.in, s.n);
    DenseLayer<double>::InputGrad(params_r_d.data(), shape, d_y_r_d, want_dx);
    DenseLayer<double>::ReluBackwardInPlace(d.post_d, want_dx);
    std::vector<float> d_x(s.in * s.n, -7.0f);
    DenseInputGrad(W, s.out, s.in, d.d_y.data(), s.n, d.post.data(), d_x.data(), DensePrecision::kBf16);
    ExpectClose(d_x.data(), want_dx, s.out);

    // Weight gradient from rounded factors, bias gradient from the exact d_y; both accumulate.
    MatrixD want_grads = d.params_d, exact_grads = d.params_d;
    DenseLayer<double>::AccumulateParamGrad(shape, x_r_d, d_y_r_d, want_grads.data());
    DenseLayer<double>::AccumulateParamGrad(shape, d.x_d, d.d_y_d, exact_grads.data());
    want_grads.rightCols(s.out) = exact_grads.rightCols(s.out);  // params are one row: weights, bias
    std::vector<float> grads = d.params;
    DenseAccumulateParamGrad(d.d_y.data(), s.out, d.x.data(), s.in, s.n, grads.data(), grads.data() + n_weights,
                             DensePrecision::kBf16);
    ExpectClose(grads.data(), want_grads, static_cast<int>(s.n));
  }
}

// On the fastest backend this machine has (AMX where the CPU and the kernel allow it).
TEST(DenseKernels, Bf16ProductsMatchTheLayerDefinitionOnRoundedFactors) {
  SCOPED_TRACE(DenseBf16BackendName(ActiveDenseBf16Backend()));
  ExpectBf16ProductsMatchTheLayerDefinition();
}

// With AMX turned off: the AVX512-BF16 kernels (or the emulation), also on machines that have AMX.
TEST(DenseKernels, Bf16ProductsWithoutAmxMatchTheLayerDefinitionOnRoundedFactors) {
  AllowDenseAmx(false);
  SCOPED_TRACE(DenseBf16BackendName(ActiveDenseBf16Backend()));
  EXPECT_NE(ActiveDenseBf16Backend(), DenseBf16Backend::kAmx);
  ExpectBf16ProductsMatchTheLayerDefinition();
  AllowDenseAmx(true);
}

// DenseChainApply on the fast field's two MLPs (and a chain the fused AMX path does not take: an
// output over 64): against the double definition, each layer's input rounded to bf16 as DenseApply
// rounds it, and exactly equal to DenseApply layer by layer, which the training forward runs (the
// renders and the training step must see one field). Sample counts: the AMX batch minimum, partial
// 16-sample tiles, and one below the minimum.
TEST(DenseKernels, ChainApplyMatchesTheDefinitionAndEqualsItsLayersOneByOne) {
  const std::vector<std::vector<int>> chains = {{32, 64, 16}, {32, 64, 64, 3}, {20, 80, 5}};
  for (DensePrecision precision : {DensePrecision::kBf16, DensePrecision::kFp32}) {
    for (const std::vector<int>& widths : chains) {
      for (size_t n : {size_t{2111}, size_t{32}, size_t{31}, size_t{7}}) {
        SCOPED_TRACE(testing::Message() << (precision == DensePrecision::kBf16 ? "bf16" : "fp32") << ", "
                                        << widths.size() - 1 << " layers from " << widths[0] << ", n = " << n);
        std::mt19937 rng(9);
        std::uniform_real_distribution<float> uniform(-1, 1);
        const int n_layers = static_cast<int>(widths.size()) - 1;
        std::vector<std::vector<float>> params(n_layers);
        std::vector<DenseChainLayer> layers(n_layers);
        for (int l = 0; l < n_layers; ++l) {
          params[l].resize(static_cast<size_t>(widths[l + 1]) * (widths[l] + 1));
          for (float& v : params[l]) v = uniform(rng);
          layers[l] = {params[l].data(), params[l].data() + static_cast<size_t>(widths[l + 1]) * widths[l], widths[l],
                       widths[l + 1]};
        }
        std::vector<float> x(widths[0] * n);
        for (float& v : x) v = uniform(rng);
        std::vector<float> y(widths.back() * n, -7.0f);
        DenseChainApply(layers.data(), n_layers, x.data(), n, y.data(), precision);

        std::vector<float> layer_in = x, layer_out;
        MatrixD want = AsMatrix(x, widths[0]);
        for (int l = 0; l < n_layers; ++l) {
          const bool last = l + 1 == n_layers;
          layer_out.assign(widths[l + 1] * n, -7.0f);
          DenseApply(layers[l].weight, layers[l].bias, widths[l + 1], widths[l], layer_in.data(), n,
                     last ? DenseEpilogue::kNone : DenseEpilogue::kRelu, nullptr, layer_out.data(), precision);
          layer_in = layer_out;
          // The definition: DenseApply's rounding of each factor (kBf16), products summed exactly.
          std::vector<float> weights(params[l].begin(), params[l].begin() + layers[l].out * layers[l].in);
          MatrixD input = want;
          if (precision == DensePrecision::kBf16) {
            weights = RoundedToBf16(weights);
            for (Eigen::Index k = 0; k < input.size(); ++k) input(k) = RoundToBf16(static_cast<float>(input(k)));
          }
          MatrixD next = AsMatrix(weights, widths[l + 1]) * input;
          const std::vector<float> bias(params[l].end() - widths[l + 1], params[l].end());
          next.colwise() += AsMatrix(bias, widths[l + 1]).col(0);
          if (!last) next = next.cwiseMax(0.0);
          want = next;
        }
        for (size_t k = 0; k < y.size(); ++k) ASSERT_EQ(y[k], layer_in[k]) << "output " << k;
        // Rounding the float hidden activations to bf16 can flip a rounding against the double
        // reference's: a bf16 step (2^-8 relative) on one input of the next layer.
        for (Eigen::Index j = 0; j < want.cols(); ++j) {
          for (Eigen::Index i = 0; i < want.rows(); ++i) {
            ASSERT_NEAR(y[j * want.rows() + i], want(i, j), 2e-2 * (1.0 + std::abs(want(i, j)))) << i << ", " << j;
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace nerf
