#include "pipeline/session.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "util/test_util.h"

namespace nerf {
namespace {

Checkpoint WithConfig(const nlohmann::json& config) {
  Checkpoint checkpoint;
  checkpoint.SetBytes(Checkpoint::kConfigKey, nlohmann::json{{"config", config}, {"data", "scene"}}.dump());
  checkpoint.SetInteger(Checkpoint::kStepKey, 0);
  return checkpoint;
}

TEST(ParseCheckpointMetadata, ReadsTheConfigAndDataFolderItWasWrittenWith) {
  PipelineConfig config;
  config.fast.field.mlp_precision = "fp32";
  config.fast.learning_rate = 0.005;
  const CheckpointInfo info = ParseCheckpointMetadata(WithConfig(ConfigToJson(config)), "model.ckpt");
  EXPECT_EQ(info.data_dir, "scene");
  EXPECT_EQ(info.config.fast.field.mlp_precision, "fp32");
  EXPECT_EQ(info.config.fast.learning_rate, 0.005);
}

// Checkpoints written before fast.mlp_precision held fast.bf16_mlp: they load with the precision
// they were trained in.
TEST(ParseCheckpointMetadata, ReadsTheEarlierBf16FlagAsTheMlpPrecision) {
  for (const bool bf16 : {true, false}) {
    nlohmann::json config = ConfigToJson(PipelineConfig{});
    config["fast"].erase("mlp_precision");
    config["fast"]["bf16_mlp"] = bf16;
    const CheckpointInfo info = ParseCheckpointMetadata(WithConfig(config), "old.ckpt");
    EXPECT_EQ(info.config.fast.field.mlp_precision, bf16 ? "bf16" : "fp32");
  }
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  config["fast"]["bf16_mlp"] = "yes";
  EXPECT_INPUT_ERROR(ParseCheckpointMetadata(WithConfig(config), "odd.ckpt"), "unknown option 'bf16_mlp'");
}

// Checkpoints written before fast.budget_decay_360 annealed 360 scenes by fast.budget_decay: a
// resumed run keeps the schedule it was trained with.
TEST(ParseCheckpointMetadata, GivesEarlierCheckpoints360ScenesTheirBudgetDecay) {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  config["fast"].erase("budget_decay_360");
  config["fast"]["budget_decay"] = 0.1;
  const CheckpointInfo info = ParseCheckpointMetadata(WithConfig(config), "old.ckpt");
  EXPECT_EQ(info.config.fast.budget_decay, 0.1);
  EXPECT_EQ(info.config.fast.budget_decay_360, 0.1);
  config["fast"]["budget_decay_360"] = 0.5;
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "new.ckpt").config.fast.budget_decay_360, 0.5);
}

// Checkpoints written before the hash tables' weight decay trained without it.
TEST(ParseCheckpointMetadata, GivesEarlierCheckpointsNoHashWeightDecay) {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "new.ckpt").config.fast.hash_l2_ndc, 0.07);
  for (const char* key : {"hash_l2", "hash_l2_ndc", "hash_l2_360"}) config["fast"].erase(key);
  const CheckpointInfo info = ParseCheckpointMetadata(WithConfig(config), "old.ckpt");
  EXPECT_EQ(info.config.fast.hash_l2, 0.0);
  EXPECT_EQ(info.config.fast.hash_l2_ndc, 0.0);
  EXPECT_EQ(info.config.fast.hash_l2_360, 0.0);
}

// Checkpoints from before fast.finest_resolution_ndc trained NDC scenes on fast.grid.finest_resolution:
// they load with the NDC resolution 0 (that one), so their grid and parameter count stay.
TEST(ParseCheckpointMetadata, KeepsTheGridOfEarlierNdcCheckpoints) {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "new.ckpt").config.fast.finest_resolution_ndc, 1024);
  config["fast"].erase("finest_resolution_ndc");
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "old.ckpt").config.fast.finest_resolution_ndc, 0);
}

// Checkpoints from before fast.batch_samples_ndc trained every space on fast.batch_samples: a resumed
// run keeps its batch.
TEST(ParseCheckpointMetadata, KeepsTheBatchOfEarlierNdcCheckpoints) {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "new.ckpt").config.fast.batch_samples_ndc, 1 << 16);
  config["fast"].erase("batch_samples_ndc");
  config["fast"]["batch_samples"] = 1 << 17;
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "old.ckpt").config.fast.batch_samples_ndc, 1 << 17);
}

TEST(ParseCheckpointMetadata, KeepsTheLearningRateDecayOfEarlierNdcCheckpoints) {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "new.ckpt").config.fast.lrate_decay_ndc, 10);
  config["fast"].erase("lrate_decay_ndc");
  config["fast"]["lrate_decay"] = 20;
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config), "old.ckpt").config.fast.lrate_decay_ndc, 20);
}

TEST(ResolveMlpPrecision, AutoTakesBf16OnlyWhereTheCpuMultipliesIt) {
  FastFieldConfig config;
  std::string reason;
  const bool native_bf16 = ActiveDenseBf16Backend() != DenseBf16Backend::kEmulated;
  EXPECT_EQ(ResolveMlpPrecision(config, &reason), native_bf16 ? DensePrecision::kBf16 : DensePrecision::kFp32);
  EXPECT_NE(reason.find("default"), std::string::npos) << reason;
  config.mlp_precision = "bf16";
  EXPECT_EQ(ResolveMlpPrecision(config, &reason), DensePrecision::kBf16);
  EXPECT_NE(reason.find("set by option"), std::string::npos) << reason;
  config.mlp_precision = "fp32";
  EXPECT_EQ(ResolveMlpPrecision(config), DensePrecision::kFp32);
}

}  // namespace
}  // namespace nerf
