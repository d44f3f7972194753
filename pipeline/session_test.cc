#include "pipeline/session.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "util/test_util.h"

namespace nerf {
namespace {

// `space`: the ray space the checkpoint records ("": none, as before 2026-12-22).
Checkpoint WithConfig(const nlohmann::json& config, const std::string& space = "") {
  Checkpoint checkpoint;
  nlohmann::json meta{{"config", config}, {"data", "scene"}};
  if (!space.empty()) meta["space"] = space;
  checkpoint.SetBytes(Checkpoint::kConfigKey, meta.dump());
  checkpoint.SetInteger(Checkpoint::kStepKey, 0);
  return checkpoint;
}

// A config as checkpoints recorded it before the presets by ray space: NDC and 360 scenes read
// their own options under suffixed keys, at these defaults.
nlohmann::json ConfigWithSuffixedKeys() {
  nlohmann::json config = ConfigToJson(PipelineConfig{});
  config["fast"].update({{"batch_samples_ndc", 1 << 16},
                         {"lrate_decay_ndc", 10.0},
                         {"lrate_decay_360", 0.0},
                         {"budget_decay_360", 0.3},
                         {"distortion_weight_ndc", 0.01},
                         {"distortion_weight_360", 0.2},
                         {"hash_l2_ndc", 0.07},
                         {"hash_l2_360", 0.0},
                         {"finest_resolution_ndc", 1024.0}});
  return config;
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

// The suffixed key of the space a checkpoint trained in becomes the plain key, so it resumes,
// evaluates and renders with the options it trained with; the other spaces' keys go.
TEST(ParseCheckpointMetadata, TakesTheSuffixedKeysOfTheSpaceItTrainedIn) {
  const FastModelConfig ndc = ParseCheckpointMetadata(WithConfig(ConfigWithSuffixedKeys(), "ndc"), "a.ckpt").config.fast;
  EXPECT_EQ(ndc.batch_samples, 1 << 16);
  EXPECT_EQ(ndc.lrate_decay, 10);
  EXPECT_EQ(ndc.distortion_weight, 0.01);
  EXPECT_EQ(ndc.hash_l2, 0.07);
  EXPECT_EQ(ndc.field.grid.finest_resolution, 1024);
  EXPECT_EQ(ndc.budget_decay, 1);
  const FastModelConfig contracted =
      ParseCheckpointMetadata(WithConfig(ConfigWithSuffixedKeys(), "contracted"), "b.ckpt").config.fast;
  EXPECT_EQ(contracted.lrate_decay, 0);
  EXPECT_EQ(contracted.budget_decay, 0.3);
  EXPECT_EQ(contracted.distortion_weight, 0.2);
  EXPECT_EQ(contracted.hash_l2, 0);
  EXPECT_EQ(contracted.batch_samples, 1 << 17);
  EXPECT_EQ(contracted.field.grid.finest_resolution, 2048);
  const FastModelConfig box = ParseCheckpointMetadata(WithConfig(ConfigWithSuffixedKeys(), "box"), "c.ckpt").config.fast;
  EXPECT_EQ(box.lrate_decay, 20);
  EXPECT_EQ(box.distortion_weight, 0);
  EXPECT_EQ(box.field.grid.finest_resolution, 2048);
}

// A checkpoint that did not record its space (before 2026-12-22) read its suffixed keys by the
// space of the scene it was used on; ConfigFor does the same.
TEST(ParseCheckpointMetadata, TakesTheSceneSpaceForCheckpointsThatDidNotRecordTheirs) {
  const CheckpointInfo info = ParseCheckpointMetadata(WithConfig(ConfigWithSuffixedKeys()), "old.ckpt");
  EXPECT_TRUE(info.trained_space.empty());
  PreparedScene fern;
  fern.space.ndc = true;
  PreparedScene lego;
  EXPECT_EQ(info.ConfigFor(fern).fast.lrate_decay, 10);
  EXPECT_EQ(info.ConfigFor(lego).fast.lrate_decay, 20);
  // The space recorded wins over the scene's (a checkpoint used on another scene keeps its field).
  const CheckpointInfo ndc = ParseCheckpointMetadata(WithConfig(ConfigWithSuffixedKeys(), "ndc"), "new.ckpt");
  EXPECT_EQ(ndc.ConfigFor(lego).fast.field.grid.finest_resolution, 1024);
}

// Checkpoints written before fast.budget_decay_360 annealed 360 scenes by fast.budget_decay: a
// resumed run keeps the schedule it was trained with.
TEST(ParseCheckpointMetadata, GivesEarlierCheckpoints360ScenesTheirBudgetDecay) {
  nlohmann::json config = ConfigWithSuffixedKeys();
  config["fast"].erase("budget_decay_360");
  config["fast"]["budget_decay"] = 0.1;
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config, "contracted"), "old.ckpt").config.fast.budget_decay, 0.1);
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config, "box"), "old.ckpt").config.fast.budget_decay, 0.1);
}

// Checkpoints written before the hash tables' weight decay trained without it.
TEST(ParseCheckpointMetadata, GivesEarlierCheckpointsNoHashWeightDecay) {
  nlohmann::json config = ConfigWithSuffixedKeys();
  for (const char* key : {"hash_l2", "hash_l2_ndc", "hash_l2_360"}) config["fast"].erase(key);
  for (const char* space : {"ndc", "box", "contracted"}) {
    EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config, space), "old.ckpt").config.fast.hash_l2, 0.0) << space;
  }
}

// Checkpoints from before fast.finest_resolution_ndc trained NDC scenes on fast.grid.finest_resolution:
// their grid and parameter count stay.
TEST(ParseCheckpointMetadata, KeepsTheGridOfEarlierNdcCheckpoints) {
  nlohmann::json config = ConfigWithSuffixedKeys();
  config["fast"].erase("finest_resolution_ndc");
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config, "ndc"), "old.ckpt").config.fast.field.grid.finest_resolution,
            2048);
  config["fast"]["finest_resolution_ndc"] = 0;  // 0: the grid's own
  EXPECT_EQ(ParseCheckpointMetadata(WithConfig(config, "ndc"), "old.ckpt").config.fast.field.grid.finest_resolution,
            2048);
}

// Checkpoints from before fast.batch_samples_ndc and fast.lrate_decay_ndc trained every space on
// fast.batch_samples and fast.lrate_decay: a resumed run keeps them.
TEST(ParseCheckpointMetadata, KeepsTheBatchAndDecayOfEarlierNdcCheckpoints) {
  nlohmann::json config = ConfigWithSuffixedKeys();
  config["fast"].erase("batch_samples_ndc");
  config["fast"].erase("lrate_decay_ndc");
  config["fast"]["batch_samples"] = 1 << 17;
  config["fast"]["lrate_decay"] = 20;
  const FastModelConfig ndc = ParseCheckpointMetadata(WithConfig(config, "ndc"), "old.ckpt").config.fast;
  EXPECT_EQ(ndc.batch_samples, 1 << 17);
  EXPECT_EQ(ndc.lrate_decay, 20);
}

// Today's configs have no suffixed keys; one given in a config file is refused by name.
TEST(ParseCheckpointMetadata, TodaysConfigsHaveNoSuffixedKeys) {
  const nlohmann::json config = ConfigToJson(PipelineConfig{});
  for (const char* key : {"batch_samples_ndc", "lrate_decay_ndc", "lrate_decay_360", "budget_decay_360",
                          "distortion_weight_ndc", "distortion_weight_360", "hash_l2_ndc", "hash_l2_360",
                          "finest_resolution_ndc"}) {
    EXPECT_FALSE(config["fast"].contains(key)) << key;
  }
  PipelineConfig target;
  EXPECT_INPUT_ERROR(ApplyConfigText(R"({"fast": {"lrate_decay_ndc": 5}})", "my.json", &target), "lrate_decay_ndc");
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
