#include "nerf/optim/adam.h"

#include <gtest/gtest.h>

#include <cmath>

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

TEST(Adam, RejectsBadOptions) {
  AdamOptions options;
  options.beta1 = 1.0;
  EXPECT_THROW(Adam(1, options), std::invalid_argument);
}

}  // namespace
}  // namespace nerf
