#include "nerf/optim/adam.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <vector>

namespace nerf {
namespace {

TEST(Adam, FirstStepsMatchPytorchByHand) {
  // Constant gradient g: m_hat = g and v_hat = g^2 at every step, so each step moves lr * g / (|g| +
  // eps) (torch.optim.Adam gives the same numbers).
  Adam adam(2);
  float params[2] = {1.0f, -2.0f};
  const float grads[2] = {0.5f, -3.0f};
  adam.Step(0.1, grads, params);
  EXPECT_NEAR(params[0], 1.0 - 0.1 * 0.5 / (0.5 + 1e-8), 1e-6);
  EXPECT_NEAR(params[1], -2.0 + 0.1, 1e-6);
  adam.Step(0.1, grads, params);
  EXPECT_NEAR(params[0], 0.8, 1e-6);
  EXPECT_EQ(adam.step(), 2);
  // Moments: m = (1 - 0.9^2) g, v = (1 - 0.999^2) g^2.
  EXPECT_NEAR(adam.first_moment()[0], 0.19 * 0.5, 1e-7);
  EXPECT_NEAR(adam.second_moment()[0], (1 - 0.999 * 0.999) * 0.25, 1e-9);
}

TEST(Adam, MinimisesAQuadratic) {
  Adam adam(1);
  float x = 5.0f;
  for (int i = 0; i < 2000; ++i) {
    const float grad = 2.0f * (x - 3.0f);
    adam.Step(0.05, &grad, &x);
  }
  EXPECT_NEAR(x, 3.0f, 1e-2);
}

TEST(Adam, LearningRateDecaysTenfoldOverDecaySteps) {
  EXPECT_DOUBLE_EQ(DecayedLearningRate(5e-4, 250, 0), 5e-4);
  EXPECT_NEAR(DecayedLearningRate(5e-4, 250, 250000), 5e-5, 1e-15);
  EXPECT_NEAR(DecayedLearningRate(5e-4, 250, 125000), 5e-4 / std::sqrt(10.0), 1e-12);
}

// The blocked SIMD update against the rule entry by entry, over a length that is not a multiple of
// the block, with a sparse range that starts and ends inside blocks: zero gradients in the range
// leave their entries alone, everywhere else every entry moves.
TEST(Adam, SparseRangeLeavesZeroGradientEntriesAloneAndUpdatesTheRest) {
  const size_t n = 1000, sparse_begin = 100, sparse_end = 901;
  AdamOptions options;
  options.beta1 = 0.9;
  options.beta2 = 0.99;
  options.epsilon = 1e-15;
  Adam adam(n, options);
  adam.set_sparse_range(sparse_begin, sparse_end);
  const float one_minus_b1 = static_cast<float>(1.0 - 0.9), one_minus_b2 = static_cast<float>(1.0 - 0.99);
  std::vector<float> params(n), m(n, 0.0f), v(n, 0.0f);
  for (size_t i = 0; i < n; ++i) params[i] = 0.01f * static_cast<float>(i % 17) - 0.05f;
  std::vector<float> expected = params;
  const std::vector<float> initial = params;
  for (int step = 1; step <= 3; ++step) {
    std::vector<float> grads(n, 0.0f);
    for (size_t i = 0; i < n; ++i) {
      if ((i * 7 + step) % 5 != 0 && !(i >= 256 && i < 320)) grads[i] = 0.1f * std::sin(0.37f * i + step);
    }
    grads[260] = -0.0f;  // a zero gradient too
    adam.Step(1e-2, grads.data(), params.data());
    const double c1 = 1 - std::pow(0.9, step), c2 = 1 - std::pow(0.99, step);
    for (size_t i = 0; i < n; ++i) {
      const float g = grads[i];
      if (g == 0.0f && i >= sparse_begin && i < sparse_end) continue;
      m[i] = 0.9f * m[i] + one_minus_b1 * g;
      v[i] = 0.99f * v[i] + one_minus_b2 * g * g;
      expected[i] -= static_cast<float>(1e-2 / c1) * m[i] / (std::sqrt(v[i]) * static_cast<float>(1 / std::sqrt(c2)) + 1e-15f);
    }
    for (size_t i = 0; i < n; ++i) {
      ASSERT_NEAR(params[i], expected[i], 1e-6f * (1 + std::abs(expected[i]))) << "step " << step << ", entry " << i;
    }
  }
  // A whole block (256..319) of zero gradients inside the range, and zeros outside it.
  EXPECT_EQ(params[300], initial[300]);
  EXPECT_EQ(params[260], initial[260]);
  EXPECT_EQ(adam.first_moment()[300], 0.0f);
  EXPECT_NE(adam.first_moment()[0], 0.0f);
}

TEST(Adam, UpdatesAreTheSameOnOneThreadAndOnTwo) {
  // Threads take runs of blocks; each entry's update reads only its own values, so how the runs fall
  // on threads must not change a bit. Several runs of blocks, a sparse range with weight decay that
  // starts and ends inside blocks, whole zero blocks in it and a short last block.
  const size_t n = 3 * 2048 * Adam::kBlock + 100, sparse_begin = 1000, sparse_end = n - 50;
  std::vector<float> grads(n), initial(n);
  for (size_t i = 0; i < n; ++i) {
    const bool zero_block = (i / Adam::kBlock) % 3 == 1 && i >= sparse_begin && i < sparse_end;
    grads[i] = zero_block || i % 7 == 0 ? 0.0f : 0.1f * std::sin(0.37f * i);
    initial[i] = 0.01f * static_cast<float>(i % 17) - 0.05f;
  }
  std::vector<std::vector<float>> params, first_moments, second_moments;
  const int threads_before = omp_get_max_threads();
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    Adam adam(n);
    adam.set_sparse_range(sparse_begin, sparse_end, 0.1f);
    std::vector<float> p = initial;
    for (int step = 0; step < 3; ++step) adam.Step(1e-2, grads.data(), p.data());
    params.push_back(p);
    first_moments.emplace_back(adam.first_moment().begin(), adam.first_moment().end());
    second_moments.emplace_back(adam.second_moment().begin(), adam.second_moment().end());
  }
  omp_set_num_threads(threads_before);
  EXPECT_NE(params[0], initial);
  EXPECT_EQ(params[0], params[1]);
  EXPECT_EQ(first_moments[0], first_moments[1]);
  EXPECT_EQ(second_moments[0], second_moments[1]);
}

TEST(Adam, SparseL2MovesEachMinimumToWhereTheRegularisedLossHasIt) {
  // Data loss (p - 3)^2 on every entry, plus (c / 2) p^2 on the sparse range [10, 150) with c = 2:
  // the minimum is at p = 2 * 3 / (2 + c) = 1.5 inside the range and 3 outside. The range's edges
  // cross SIMD blocks (10, 150), and the last block is short (200 entries).
  const size_t n = 200;
  AdamOptions options;
  options.beta2 = 0.99;
  Adam adam(n, options);
  adam.set_sparse_range(10, 150, 2.0f);
  std::vector<float> params(n, 0.0f), grads(n);
  for (int step = 0; step < 3000; ++step) {
    for (size_t i = 0; i < n; ++i) grads[i] = 2.0f * (params[i] - 3.0f);
    grads[70] = 0.0f;  // no sample reached it: no data gradient and no L2 either
    adam.Step(step < 2000 ? 0.05 : 0.005, grads.data(), params.data());
  }
  for (size_t i = 0; i < n; ++i) {
    if (i == 70) {
      EXPECT_EQ(params[i], 0.0f);
    } else {
      EXPECT_NEAR(params[i], i >= 10 && i < 150 ? 1.5f : 3.0f, 2e-2f) << "entry " << i;
    }
  }
}

TEST(Adam, RejectsASparseRangeOutsideItsParametersOrANegativeL2) {
  Adam adam(100);
  EXPECT_THROW(adam.set_sparse_range(0, 101), std::invalid_argument);
  EXPECT_THROW(adam.set_sparse_range(60, 50), std::invalid_argument);
  EXPECT_THROW(adam.set_sparse_range(0, 10, -1.0f), std::invalid_argument);
}

TEST(Adam, RejectsBadOptions) {
  AdamOptions options;
  options.beta1 = 1.0;
  EXPECT_THROW(Adam(1, options), std::invalid_argument);
}

}  // namespace
}  // namespace nerf
