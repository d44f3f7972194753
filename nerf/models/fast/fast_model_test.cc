#include "nerf/models/fast/fast_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "datasets/blender_loader.h"
#include "datasets/llff_loader.h"
#include "nerf/models/fast/tiny_fast_config.h"
#include "util/test_util.h"

namespace nerf {
namespace {

// The hash tables' sum of squares after 30 steps on lego_small (a box scene) with these weight
// decays, and how many entries moved from their initial values.
struct HashTableState {
  double sum_of_squares = 0;
  size_t moved = 0;
};

HashTableState HashTablesAfterTraining(double hash_l2) {
  BlenderOptions blender;
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", blender), {});
  FastModelConfig config = TinyFastModelConfig();
  config.hash_l2 = hash_l2;
  FastModel model(config, &scene);
  const std::vector<float> initial(model.params().begin(), model.params().end());
  for (int step = 0; step < 30; ++step) model.Step();
  HashTableState state;
  for (size_t i = 0; i < model.layout().grid().n_params(); ++i) {
    state.sum_of_squares += static_cast<double>(model.params()[i]) * model.params()[i];
    state.moved += model.params()[i] != initial[i];
  }
  return state;
}

// The weight decay shrinks the tables and touches no entry that no sample reached (the entries
// that moved are the same count).
TEST(FastModel, HashWeightDecayShrinksTheReachedEntriesOnly) {
  const HashTableState plain = HashTablesAfterTraining(0);
  const HashTableState decayed = HashTablesAfterTraining(100);
  ASSERT_GT(plain.moved, 0u);
  EXPECT_LT(decayed.sum_of_squares, 0.9 * plain.sum_of_squares);
  EXPECT_NEAR(static_cast<double>(decayed.moved), static_cast<double>(plain.moved), 0.05 * plain.moved);
}

// Every scene space trains the grid and batch of its config: the presets by space
// (pipeline/presets.cc) set them before the model is made, and the model applies no rule of its own.
TEST(FastModel, EverySpaceTrainsTheGridOfItsConfig) {
  LlffOptions llff;
  llff.load_images = false;
  const PreparedScene fern = PrepareScene(LoadLlffScene(EmbeddedDataDir() + "/fern", llff), {});
  const PreparedScene lego = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  ASSERT_TRUE(fern.space.ndc);
  ASSERT_FALSE(lego.space.ndc);
  FastModelConfig config = TinyFastModelConfig();  // finest level 32
  EXPECT_EQ(FastModel(config, &fern).layout().grid().config().finest_resolution, 32);
  EXPECT_EQ(FastModel(config, &lego).layout().grid().config().finest_resolution, 32);
  config.field.grid.finest_resolution = 16;
  EXPECT_EQ(FastModel(config, &fern).layout().grid().config().finest_resolution, 16);
}

// Known answers of the schedule: the step decay (10x per lrate_decay thousand steps) times the
// budget's anneal (budget_decay at the end of the budget).
TEST(FastLearningRate, StepDecayTimesTheBudgetsAnneal) {
  FastModelConfig config;
  config.learning_rate = 0.01;
  config.lrate_decay = 20;
  config.budget_decay = 0.1;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 0, 0.0), 0.01);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 20000, 0.0), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 10000, 1.0), 0.01 * std::pow(0.1, 0.5) * 0.1);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 0, 0.5), 0.01 * std::sqrt(0.1));
  // No step decay: the anneal alone.
  config.lrate_decay = 0;
  config.budget_decay = 0.01;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 20000, 0.0), 0.01);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 20000, 0.5), 0.001);
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 20000, 1.0), 0.0001);
  // budget_decay 1: no anneal, the step decay alone.
  config.lrate_decay = 10;
  config.budget_decay = 1;
  EXPECT_DOUBLE_EQ(FastLearningRate(config, 10000, 1.0), 0.001);
}

// The budget's anneal in steps: three equal drops at 1/2, 3/4 and 9/10 of the budget that reach
// budget_decay at its end, times the step decay where there is one.
TEST(FastLearningRate, StepsShapeDropsAtHalfThreeQuartersAndNineTenthsOfTheBudget) {
  FastModelConfig config;
  config.learning_rate = 0.01;
  config.lrate_decay = 0;  // no step decay
  config.budget_decay = 0.001;
  config.budget_decay_shape = "steps";
  const auto expect_rate = [&](int64_t step, double progress, double expected) {
    EXPECT_NEAR(FastLearningRate(config, step, progress), expected, 1e-12 * expected)
        << "step " << step << ", progress " << progress;
  };
  expect_rate(30000, 0.0, 0.01);
  expect_rate(30000, 0.49, 0.01);
  expect_rate(30000, 0.5, 0.001);
  expect_rate(30000, 0.74, 0.001);
  expect_rate(30000, 0.75, 1e-4);
  expect_rate(30000, 0.9, 1e-5);
  expect_rate(30000, 1.0, 1e-5);
  config.lrate_decay = 20;
  expect_rate(20000, 0.5, 1e-4);
  const SetupChoice choice = FastLearningRateChoice(config);
  EXPECT_NE(choice.reason.find("x0.001 over the budget in drops at 1/2, 3/4, 9/10 of it (fast.budget_decay)"),
            std::string::npos)
      << choice.reason;
}

// The setup report names the options that set the schedule, so a user can change them.
TEST(FastLearningRateChoice, NamesTheOptionsThatSetIt) {
  FastModelConfig config;
  const SetupChoice step_choice = FastLearningRateChoice(config);
  EXPECT_EQ(step_choice.value, "step decay");
  EXPECT_NE(step_choice.reason.find("10x down per 20k steps (fast.lrate_decay)"), std::string::npos)
      << step_choice.reason;
  EXPECT_NE(step_choice.reason.find("(fast.budget_decay 1)"), std::string::npos) << step_choice.reason;
  config.lrate_decay = 0;
  config.budget_decay = 0.3;
  const SetupChoice anneal_choice = FastLearningRateChoice(config);
  EXPECT_EQ(anneal_choice.value, "anneal only");
  EXPECT_NE(anneal_choice.reason.find("no step decay (fast.lrate_decay 0)"), std::string::npos)
      << anneal_choice.reason;
  EXPECT_NE(anneal_choice.reason.find("x0.3 over the budget (fast.budget_decay)"), std::string::npos)
      << anneal_choice.reason;
}

}  // namespace
}  // namespace nerf

namespace nerf {
namespace {

// The density at points of the scene's frame is the field's at their box coordinates where the
// occupancy grid lets rendering sample, and zero in empty cells and outside the box.
TEST(FastModel, VolumeDensityIsTheFieldsWhereRenderingSamples) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModel model(TinyFastModelConfig(), &scene);
  for (int step = 0; step < 40; ++step) model.Step();
  const SamplingBox& box = model.box();
  const OccupancyGrid& grid = model.RenderOccupancy();
  const int resolution = grid.config().resolution;
  FastField<float> field(model.layout());
  FastField<float>::Context ctx;
  int occupied = 0, empty = 0;
  for (int c = 0; c < resolution * resolution * resolution; c += 997) {
    const int x = c / (resolution * resolution), y = c / resolution % resolution, z = c % resolution;
    const float unit[3] = {(x + 0.5f) / resolution, (y + 0.5f) / resolution, (z + 0.5f) / resolution};
    float point[3];
    for (int a = 0; a < 3; ++a) point[a] = box.min[a] + unit[a] * (box.max[a] - box.min[a]);
    float density = -1;
    ASSERT_TRUE(model.VolumeDensityAt(point, 1, &density));
    if (grid.OccupiedCell(x, y, z)) {
      float raw[4];
      field.Forward(model.params().data(), unit, nullptr, 1, &ctx, raw, FieldPass::kInference);
      EXPECT_NEAR(density, raw[3], 1e-4f * std::max(1.0f, raw[3]));
      ++occupied;
    } else {
      EXPECT_EQ(density, 0.0f);
      ++empty;
    }
  }
  EXPECT_GT(occupied, 0);
  EXPECT_GT(empty, 0);
  const float outside[3] = {box.max[0] + 0.1f, 0, 0};
  float density = -1;
  ASSERT_TRUE(model.VolumeDensityAt(outside, 1, &density));
  EXPECT_EQ(density, 0.0f);
}

}  // namespace
}  // namespace nerf
