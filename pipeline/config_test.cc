#include "pipeline/config.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace nerf
