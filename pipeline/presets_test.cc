#include "pipeline/presets.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "util/test_util.h"

namespace nerf {
namespace {
using json = nlohmann::json;

PreparedScene SceneOf(SceneKind kind, bool ndc, bool contracted) {
  PreparedScene scene;
  scene.kind = kind;
  scene.space.ndc = ndc;
  scene.space.contracted = contracted;
  return scene;
}

std::vector<std::string> Names(const std::vector<AppliedPreset>& presets) {
  std::vector<std::string> names;
  for (const AppliedPreset& p : presets) names.push_back(p.name);
  return names;
}

// The presets follow what the scene setup decided: the ray space and the kind of data.
TEST(ScenePresets, AreKeyedByTheRaySpaceAndTheKindOfData) {
  const PreparedScene fern = SceneOf(SceneKind::kForwardFacing, true, false);
  const PreparedScene bonsai = SceneOf(SceneKind::k360, false, true);
  const PreparedScene lego = SceneOf(SceneKind::kSynthetic, false, false);
  const PreparedScene fern_without_ndc = SceneOf(SceneKind::kForwardFacing, false, false);  // --ndc off
  EXPECT_EQ(Names(ScenePresets(fern, "fast")), std::vector<std::string>{"fast ndc"});
  EXPECT_EQ(Names(ScenePresets(bonsai, "fast")), std::vector<std::string>{"fast contracted"});
  EXPECT_EQ(Names(ScenePresets(lego, "fast")), std::vector<std::string>{"fast blender"});
  EXPECT_TRUE(ScenePresets(fern_without_ndc, "fast").empty()) << "a box scene trains on the defaults";
  EXPECT_EQ(Names(ScenePresets(lego, "nerf")), std::vector<std::string>{"nerf-pytorch lego"});
  EXPECT_EQ(Names(ScenePresets(fern, "nerf")), std::vector<std::string>{"nerf-pytorch fern"});
  EXPECT_EQ(Names(ScenePresets(bonsai, "nerf")), std::vector<std::string>{"nerf-pytorch fern"});
}

// Known values: each preset sets what its scenes were tuned with, and nothing else changes.
TEST(ScenePresets, SetTheValuesTheirScenesWereTunedWith) {
  PipelineConfig fern;
  for (const AppliedPreset& p : ScenePresets(SceneOf(SceneKind::kForwardFacing, true, false), "fast")) {
    ApplyPreset(p, &fern);
  }
  EXPECT_EQ(fern.fast.batch_samples, 1 << 16);
  EXPECT_EQ(fern.fast.lrate_decay, 10);
  EXPECT_EQ(fern.fast.distortion_weight, 0.01);
  EXPECT_EQ(fern.fast.hash_l2, 0.07);
  EXPECT_EQ(fern.fast.field.grid.finest_resolution, 1024);
  EXPECT_EQ(fern.fast.budget_decay, PipelineConfig().fast.budget_decay);
  PipelineConfig bonsai;
  for (const AppliedPreset& p : ScenePresets(SceneOf(SceneKind::k360, false, true), "fast")) ApplyPreset(p, &bonsai);
  EXPECT_EQ(bonsai.fast.lrate_decay, 0);
  EXPECT_EQ(bonsai.fast.budget_decay, 0.3);
  EXPECT_EQ(bonsai.fast.distortion_weight, 0.2);
  EXPECT_EQ(bonsai.fast.hash_l2, 0);
  EXPECT_EQ(bonsai.fast.batch_samples, 1 << 17);
  PipelineConfig lego;
  for (const AppliedPreset& p : ScenePresets(SceneOf(SceneKind::kSynthetic, false, false), "fast")) {
    ApplyPreset(p, &lego);
  }
  EXPECT_EQ(lego.fast.field.grid.log2_table_size, 20);
  EXPECT_EQ(lego.fast.field.colour_hidden_layers, 2);
  EXPECT_EQ(lego.fast.lrate_decay, 0);  // no step decay: the budget's three drops instead
  EXPECT_EQ(lego.fast.budget_decay, 0.036);
  EXPECT_EQ(lego.fast.budget_decay_shape, "steps");
  EXPECT_EQ(lego.fast.field.grid.levels, PipelineConfig().fast.field.grid.levels);
}

// A flag or config file applied after a preset overrides it, and config.json keeps the record of
// what each preset set and why.
TEST(ScenePresets, AreOverriddenByFlagsAndRecordedWithTheirReasons) {
  PipelineConfig fern;
  for (const AppliedPreset& p : ScenePresets(SceneOf(SceneKind::kForwardFacing, true, false), "nerf")) {
    ApplyPreset(p, &fern);
  }
  EXPECT_EQ(fern.nerf_train.lrate_decay, 250);
  EXPECT_EQ(fern.nerf.raw_noise_std, 1.0);
  ApplyPreset(BudgetPreset(7, "nerf run's default for a forward-facing scene"), &fern);
  EXPECT_EQ(fern.minutes, 7);
  ApplyOptionText("nerf.lrate_decay", "100", "--set", &fern);
  EXPECT_EQ(fern.nerf_train.lrate_decay, 100);
  const json written = ConfigToJson(fern);
  ASSERT_EQ(written["presets"].size(), 2u);
  EXPECT_EQ(written["presets"][0]["name"], "nerf-pytorch fern");
  EXPECT_EQ(written["presets"][0]["values"]["nerf"]["lrate_decay"], 250);
  EXPECT_NE(written["presets"][1]["reason"].get<std::string>().find("nerf run's default"), std::string::npos);
  PipelineConfig back;
  ApplyConfigJson(written, "config.json", &back);
  EXPECT_EQ(ConfigToJson(back), written);
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"presets": 3})"), "c.json", &back), "c.json.presets");
}

// nerf train's budget is 10 minutes; nerf run's follows the kind of scene, and a forward-facing
// scene's fast field anneals its learning rate over that short budget.
TEST(BudgetPreset, FollowsTheCommandTheSceneAndTheModel) {
  const PreparedScene fern = SceneOf(SceneKind::kForwardFacing, true, false);
  const PreparedScene bonsai = SceneOf(SceneKind::k360, false, true);
  const PreparedScene lego = SceneOf(SceneKind::kSynthetic, false, false);
  EXPECT_EQ(BudgetPreset(TrainingCommand::kTrain, fern, "fast").values, json({{"minutes", 10}}));
  PipelineConfig run_fern;
  for (const AppliedPreset& p : ScenePresets(fern, "fast")) ApplyPreset(p, &run_fern);
  ApplyPreset(BudgetPreset(TrainingCommand::kRun, fern, "fast"), &run_fern);
  EXPECT_EQ(run_fern.minutes, 4.5);
  EXPECT_EQ(run_fern.fast.lrate_decay, 0);  // the NDC preset's step decay replaced
  EXPECT_EQ(run_fern.fast.budget_decay, 0.018);
  EXPECT_NE(run_fern.presets.back().reason.find("annealed"), std::string::npos);
  EXPECT_EQ(BudgetPreset(TrainingCommand::kRun, fern, "nerf").values, json({{"minutes", 4.5}}));
  EXPECT_EQ(BudgetPreset(TrainingCommand::kRun, bonsai, "fast").values, json({{"minutes", 10}}));
  EXPECT_EQ(BudgetPreset(TrainingCommand::kRun, lego, "fast").values, json({{"minutes", 7}}));
  EXPECT_TRUE(CommandPresets(TrainingCommand::kTrain).empty());
  EXPECT_EQ(Names(CommandPresets(TrainingCommand::kRun)), std::vector<std::string>{"nerf run"});
}

// nerf run's stopping rule is on unless a flag turns it off, and says why it is on.
TEST(RunStopPreset, EndsTrainingOnAFlatMinuteUnlessAFlagSaysOtherwise) {
  PipelineConfig config;
  EXPECT_EQ(config.stop_when_flat_minutes, 0);  // nerf train trains to the budget
  ApplyPreset(RunStopPreset(), &config);
  EXPECT_EQ(config.stop_when_flat_minutes, 1);
  EXPECT_EQ(config.stop_when_flat_db, PipelineConfig().stop_when_flat_db);
  ASSERT_EQ(config.presets.size(), 1u);
  EXPECT_NE(config.presets[0].reason.find("cap"), std::string::npos);
  ApplyOptionText("stop_when_flat_minutes", "0", "--stop-when-flat 0", &config);
  EXPECT_EQ(config.stop_when_flat_minutes, 0);
  EXPECT_EQ(PresetsSetting("stop_when_flat_minutes"), std::vector<std::string>{"nerf run (every scene): 1"});
}

// Every key a preset sets is an option, of the model it is for; `nerf options` names the presets
// that set each one.
TEST(ScenePresets, SetOnlyOptionsOfTheirModelAndAreListedByOption) {
  const std::vector<OptionInfo> options = ListConfigOptions();
  for (const ScenePreset& preset : ScenePresetTable()) {
    PipelineConfig config;
    EXPECT_NO_THROW(ApplyConfigJson(preset.values, preset.name, &config)) << preset.name;
    ASSERT_EQ(preset.values.size(), 1u) << preset.name;
    EXPECT_TRUE(preset.values.contains(preset.model)) << preset.name << " sets options of another model";
  }
  EXPECT_EQ(PresetsSetting("fast.grid.finest_resolution"),
            std::vector<std::string>{"fast ndc (forward-facing scenes in NDC space): 1024"});
  EXPECT_EQ(PresetsSetting("fast.lrate_decay").size(), 3u);
  EXPECT_TRUE(PresetsSetting("fast.learning_rate").empty());
  EXPECT_EQ(PresetValuesText(json{{"fast", {{"grid", {{"levels", 8}}}, {"hash_l2", 0.5}}}}),
            "fast.grid.levels=8, fast.hash_l2=0.5");
}

}  // namespace
}  // namespace nerf
