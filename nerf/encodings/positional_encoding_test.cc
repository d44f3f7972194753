#include "nerf/encodings/positional_encoding.h"

#include <gtest/gtest.h>

#include <cmath>

#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

TEST(PositionalEncoding, PaperSizesAndLayout) {
  PositionalEncoding positions({10, true, true, 3});
  EXPECT_EQ(positions.output_dims(), 63);
  EXPECT_EQ(PositionalEncoding({4, true, true, 3}).output_dims(), 27);
  EXPECT_EQ(PositionalEncoding({4, true, false, 3}).output_dims(), 24);
  EXPECT_DOUBLE_EQ(positions.frequencies()[9], 512.0);

  const double x[3] = {0.1, -0.2, 0.3};
  double out[63];
  positions(x, out);
  EXPECT_EQ(out[0], 0.1);
  EXPECT_EQ(out[2], 0.3);
  // [x, sin(1 x), cos(1 x), sin(2 x), cos(2 x), ...], each a 3-vector.
  EXPECT_DOUBLE_EQ(out[3], std::sin(0.1));
  EXPECT_DOUBLE_EQ(out[7], std::cos(-0.2));
  EXPECT_DOUBLE_EQ(out[9 + 2], std::sin(2 * 0.3));
  EXPECT_DOUBLE_EQ(out[3 + 6 * 9 + 3 + 1], std::cos(512 * -0.2));
}

TEST(PositionalEncoding, LinearSamplingSpacesBandsEvenly) {
  PositionalEncoding linear({4, false, true, 3});
  const std::vector<double> expected = {1.0, 10.0 / 3.0, 17.0 / 3.0, 8.0};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(linear.frequencies()[k], expected[k], 1e-14);
}

TEST(PositionalEncoding, JetDerivativesMatchNumericDifferences) {
  ExpectJetMatchesNumericDiff<3, 15>(PositionalEncoding({2, true, true, 3}), {0.3, -0.7, 1.1});
  ExpectJetMatchesNumericDiff<3, 12>(PositionalEncoding({2, false, false, 3}), {0.3, -0.7, 1.1});
}

}  // namespace
}  // namespace nerf
