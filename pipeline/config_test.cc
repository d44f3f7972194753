#include "pipeline/config.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
using json = nlohmann::json;

TEST(PipelineConfig, RoundTripsThroughJson) {
  PipelineConfig config;
  config.model = "nerf";
  config.fast.field.grid.log2_table_size = 17;
  config.nerf.n_importance = 32;
  config.minutes = 3;
  PipelineConfig back;
  ApplyConfigJson(ConfigToJson(config), "test", &back);
  EXPECT_EQ(ConfigToJson(back), ConfigToJson(config));
  EXPECT_EQ(back.fast.field.grid.log2_table_size, 17);
  EXPECT_EQ(back.nerf.n_importance, 32);
}

TEST(PipelineConfig, RejectsUnknownKeysAndBadValues) {
  PipelineConfig config;
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"lerning_rate": 1})"), "c.json", &config),
                     "c.json: unknown option 'lerning_rate'");
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"fast": {"grid": {"levels": 100}}})"), "c.json", &config),
                     "c.json.fast.grid.levels: 100 is out of range");
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"steps": 1.5})"), "c.json", &config), "expected an integer");
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"model": 3})"), "c.json", &config), "expected a string");
  EXPECT_INPUT_ERROR(ApplyConfigJson(json::parse(R"({"fast": 3})"), "c.json", &config), "expected a JSON object");
  config.model = "mystery";
  EXPECT_INPUT_ERROR(config.Check(), "model: expected fast or nerf");
  config.model = "fast";
  config.minutes = 1;
  config.steps = 10;
  EXPECT_INPUT_ERROR(config.Check(), "either minutes or steps");
}

TEST(OptionRegistry, EveryDefaultLiesInItsOwnRangeAndEveryOptionHasHelp) {
  EXPECT_NO_THROW(PipelineConfig{}.Check());
  std::set<std::string> keys;
  for (const OptionInfo& o : ListConfigOptions()) {
    EXPECT_TRUE(keys.insert(o.key).second) << "twice: " << o.key;
    EXPECT_FALSE(o.help.empty()) << o.key;
    if (o.kind == OptionInfo::Kind::kNumber || o.kind == OptionInfo::Kind::kInteger) EXPECT_LE(o.lo, o.hi) << o.key;
  }
  // Spot checks against the structs' initial values and the JSON layout.
  const std::vector<OptionInfo> options = ListConfigOptions();
  EXPECT_EQ(FindOption(options, "fast.grid.levels").default_value, "16");
  EXPECT_EQ(FindOption(options, "fast.grid.levels").Values(), "integer in [1, 32]");
  EXPECT_EQ(FindOption(options, "fast.adam_epsilon").default_value, "1e-15");
  EXPECT_EQ(FindOption(options, "ndc").Values(), "auto, on or off");
  EXPECT_EQ(FindOption(options, "nerf.N_rand").default_value, "1024");
  EXPECT_EQ(options.size(), ConfigToJson(PipelineConfig{}).flatten().size() - 1);  // - the presets record
}

TEST(OptionRegistry, StructChecksUseTheRegistryRanges) {
  FastModelConfig fast;
  fast.field.grid.levels = 0;
  EXPECT_INPUT_ERROR(fast.Check(), "grid.levels: 0 is out of range [1, 32]");
  fast = FastModelConfig{};
  fast.cameras.learning_rate = 0;
  EXPECT_INPUT_ERROR(fast.Check(), "cameras.learning_rate: 0 is out of range");
  fast = FastModelConfig{};
  fast.refine_cameras = "maybe";
  EXPECT_INPUT_ERROR(fast.Check(), "refine_cameras: expected auto, on or off, got 'maybe'");
  fast = FastModelConfig{};
  fast.initial_batch_rays = 8192;
  fast.max_batch_rays = 4096;
  EXPECT_INPUT_ERROR(fast.Check(), "initial_batch_rays <= max_batch_rays");  // a rule across fields
  TrainOptions train;
  train.precrop_frac = 0;
  EXPECT_INPUT_ERROR(train.Check(), "precrop_frac: 0 is out of range");
}

TEST(OptionRegistry, CommandLineTextSetsNestedKeysAndNamesTheFlagInErrors) {
  PipelineConfig config;
  ApplyOptionText("fast.grid.levels", "8", "--set fast.grid.levels=8", &config);
  EXPECT_EQ(config.fast.field.grid.levels, 8);
  ApplyOptionText("fast.cameras.refine_focal", "false", "--set", &config);
  EXPECT_FALSE(config.fast.cameras.refine_focal);
  ApplyOptionText("ndc", "off", "--ndc off", &config);
  EXPECT_EQ(config.ndc, "off");
  ApplyOptionText("nerf.lrate", "1e-3", "--set", &config);
  EXPECT_DOUBLE_EQ(config.nerf_train.learning_rate, 1e-3);
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.lerning_rate", "1", "--set fast.lerning_rate=1", &config),
                     "--set fast.lerning_rate=1: unknown option 'fast.lerning_rate'");
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.grid.levels", "eight", "--set fast.grid.levels=eight", &config),
                     "fast.grid.levels: expected a number, got 'eight'");
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.grid.levels", "8x", "--set", &config), "expected a number");
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.grid.levels", "100", "--set fast.grid.levels=100", &config),
                     "--set fast.grid.levels=100: fast.grid.levels: 100 is out of range [1, 32]");
  EXPECT_INPUT_ERROR(ApplyOptionText("steps", "2.5", "--steps 2.5", &config), "steps: expected an integer");
  EXPECT_INPUT_ERROR(ApplyOptionText("bf16", "yes", "--set", &config), "unknown option 'bf16'");
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.random_background", "yes", "--set", &config), "expected true or false");
  EXPECT_INPUT_ERROR(ApplyOptionText("fast.mlp_precision", "fp16", "--set", &config), "expected auto, bf16 or fp32");
}

// docs/OPTIONS.md's table is the registry's (`nerf options --markdown`), so they cannot drift.
TEST(OptionRegistry, OptionsDocTableIsTheRegistrys) {
  const std::string readme = ReadFileToString(std::string(NERF_SOURCE_DIR) + "/docs/OPTIONS.md");
  const std::string begin = "<!-- options table: nerf options --markdown -->\n", end = "<!-- end of options table -->";
  const size_t from = readme.find(begin), to = readme.find(end);
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  EXPECT_EQ(readme.substr(from + begin.size(), to - from - begin.size()), OptionTableMarkdown())
      << "regenerate docs/OPTIONS.md's table with: build/nerf options --markdown";
}

}  // namespace
}  // namespace nerf
