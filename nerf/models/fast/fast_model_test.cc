#include "nerf/models/fast/fast_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace nerf {
namespace {

// Known answers of the schedule: the step decay (10x per lrate_decay thousand steps) times the
// budget's anneal (budget_decay at the end of the budget), with 360 scenes on their own decays.
TEST(FastLearningRate, StepDecayTimesTheBudgetsAnnealWith360ScenesOnTheirOwnDecays) {
  FastModelConfig config;
  config.learning_rate = 0.01;
  config.lrate_decay = 20;
  config.lrate_decay_360 = 0;
  config.budget_decay = 0.1;
  config.budget_decay_360 = 0.01;
  RaySpace box, ndc, contracted;
  ndc.ndc = true;
  contracted.contracted = true;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, box, 0, 0.0), 0.01);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, box, 20000, 0.0), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, ndc, 10000, 1.0), 0.01 * std::pow(0.1, 0.5) * 0.1);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, box, 0, 0.5), 0.01 * std::sqrt(0.1));
  // 360: no step decay, only their own anneal.
  EXPECT_DOUBLE_EQ(FastLearningRate(config, contracted, 20000, 0.0), 0.01);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, contracted, 20000, 0.5), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, contracted, 20000, 1.0), 0.0001);
  config.lrate_decay_360 = 10;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, contracted, 10000, 0.0), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, box, 20000, 0.0), 0.001);
  // budget_decay 1: no anneal, the step decay alone.
  config.budget_decay = 1;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, box, 20000, 1.0), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, contracted, 0, 1.0), 0.0001);
}

}  // namespace
}  // namespace nerf
