#include "pipeline/flat_curve_rule.h"

#include <gtest/gtest.h>

namespace nerf {
namespace {

TEST(FlatCurveRule, OffWithNoWindow) {
  FlatCurveRule rule(0, 0.05);
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(rule.Add(60 * k, 25.0));
}

// Estimates every minute, window 2 minutes: a rising curve goes on; once the best of the last two
// minutes is under 0.05 dB above the best before them, it is flat.
TEST(FlatCurveRule, EndsOnceTheLastWindowGainsTooLittle) {
  FlatCurveRule rule(2, 0.05);
  EXPECT_FALSE(rule.Add(60, 20.0));
  EXPECT_FALSE(rule.Add(120, 24.0));   // window (0, 120]: no estimate before it
  EXPECT_FALSE(rule.Add(180, 25.0));   // window (60, 180]: 25 against 20 before
  EXPECT_FALSE(rule.Add(240, 25.5));   // (120, 240]: 25.5 against 24
  EXPECT_FALSE(rule.Add(300, 25.6));   // (180, 300]: 25.6 against 25
  EXPECT_FALSE(rule.Add(360, 25.58));  // (240, 360]: 25.6 against 25.5: +0.1
  EXPECT_TRUE(rule.Add(420, 25.62));   // (300, 420]: 25.62 against 25.6: +0.02
  EXPECT_NE(rule.Reason().find("gained +0.02 dB in the last 2 minutes (best 25.62 dB against 25.60 before them"),
            std::string::npos)
      << rule.Reason();
}

// The bests are compared, not the last estimates: a dip inside the window does not end a run whose
// best still rises; a window whose best falls below the best before it is flat.
TEST(FlatCurveRule, ComparesTheWindowsBestWithTheBestBeforeIt) {
  FlatCurveRule rising(1, 0.05);
  EXPECT_FALSE(rising.Add(60, 20.0));
  EXPECT_FALSE(rising.Add(120, 22.0));
  EXPECT_TRUE(rising.Add(180, 21.0));  // the last minute's best, 21, is below the 22 before it
  EXPECT_NE(rising.Reason().find("gained -1.00 dB"), std::string::npos) << rising.Reason();
  FlatCurveRule wide(2, 0.05);
  wide.Add(60, 20.0);
  wide.Add(120, 22.0);
  wide.Add(180, 23.0);
  EXPECT_FALSE(wide.Add(240, 22.5));  // (120, 240]: best 23 against 20
}

// A field that starts over begins a new curve: its low first estimates are not compared with the
// old field's.
TEST(FlatCurveRule, ARestartedFieldBeginsANewCurve) {
  FlatCurveRule rule(1, 0.05);
  rule.Add(60, 20.0);
  rule.Add(120, 24.0);
  rule.Restart();
  EXPECT_FALSE(rule.Add(180, 15.0));  // nothing before its window
  EXPECT_FALSE(rule.Add(240, 19.0));  // 19 against 15, not against the old 24
  EXPECT_TRUE(rule.Add(300, 19.01));
}

}  // namespace
}  // namespace nerf
