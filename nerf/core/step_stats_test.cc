#include "nerf/core/step_stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace nerf {
namespace {

TEST(NonFiniteStage, FiniteValuesPass) {
  // Extremes that are still finite: the largest and smallest normal floats, a denormal, -0.
  const std::vector<float> grads = {0.0f,
                                    -0.0f,
                                    1.0f,
                                    -3.5f,
                                    std::numeric_limits<float>::max(),
                                    -std::numeric_limits<float>::max(),
                                    std::numeric_limits<float>::min(),
                                    std::numeric_limits<float>::denorm_min()};
  EXPECT_EQ(NonFiniteStage(0.5, grads.data(), grads.size()), "");
  EXPECT_EQ(NonFiniteStage(0.5, grads.data(), 0), "");
}

TEST(NonFiniteStage, NamesTheStage) {
  const float kBad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                        -std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::quiet_NaN()};
  // At every position of an array long enough for the vectorised loop and its remainder.
  for (float bad : kBad) {
    for (size_t position = 0; position < 37; ++position) {
      std::vector<float> grads(37, 1.0f);
      grads[position] = bad;
      EXPECT_EQ(NonFiniteStage(0.5, grads.data(), grads.size()), "gradients") << bad << " at " << position;
    }
  }
  const float one = 1.0f;
  EXPECT_EQ(NonFiniteStage(std::nan(""), &one, 1), "loss");
  EXPECT_EQ(NonFiniteStage(std::numeric_limits<double>::infinity(), &one, 1), "loss");
}

}  // namespace
}  // namespace nerf
