#include "pipeline/cli_flags.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "pipeline/command_options.h"

namespace nerf {
namespace {

// Parses `args` (after the program name) into a fresh app with the flags of `target`.
template <typename Args>
void Parse(std::vector<std::string> args, Args* target, std::map<std::string, std::string> names = {}) {
  CLI::App app;
  AddRegistryFlags(&app, target, names);
  std::vector<const char*> argv = {"nerf"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(RegistryFlags, SetTheirFieldsWithTheRegistrysRangesAndChoices) {
  PosesArgs poses;
  Parse({"photos", "-o", "scene", "--sift-size", "800", "--matcher", "sequential", "--max-camera-isolation", "0"},
        &poses, {{"images", "images"}, {"out", "-o,--out"}});
  EXPECT_EQ(poses.images_dir, "photos");
  EXPECT_EQ(poses.scene_dir, "scene");
  EXPECT_EQ(poses.sift_size, 800);
  EXPECT_EQ(poses.matcher, "sequential");
  EXPECT_EQ(poses.max_camera_isolation, 0);
  EXPECT_EQ(poses.max_features, PosesArgs().max_features) << "a flag not given keeps its default";
  PosesArgs again;
  try {
    Parse({"--sift-size", "50"}, &again);
    ADD_FAILURE() << "below the range [100, 10000]";
  } catch (const CLI::ValidationError& e) {
    EXPECT_EQ(std::string(e.what()), "--sift-size: expected an integer in [100, 10000], got 50");
  }
  EXPECT_THROW(Parse({"--sift-size", "800.5"}, &again), CLI::ValidationError) << "not an integer";
  EXPECT_THROW(Parse({"--sift-size", "8x"}, &again), CLI::ValidationError);
  EXPECT_THROW(Parse({"--matcher", "fast"}, &again), CLI::ValidationError);
  EvalArgs eval;
  Parse({"--refine-test-poses", "--split", "train"}, &eval);
  EXPECT_TRUE(eval.refine_test_poses);
  EXPECT_EQ(eval.split, "train");
}

// Every option of every subcommand's args has its flag, and its help says the default.
TEST(RegistryFlags, EveryOptionOfEverySubcommandHasAFlagWithItsDefault) {
  const auto check = [](auto args, const char* command) {
    CLI::App app;
    AddRegistryFlags(&app, &args);
    for (const OptionInfo& option : ListOptions(args)) {
      const CLI::Option* flag = app.get_option_no_throw(FlagName(option.key));
      ASSERT_NE(flag, nullptr) << command << " " << option.key;
      if (option.kind == OptionInfo::Kind::kNumber || option.kind == OptionInfo::Kind::kInteger) {
        EXPECT_NE(flag->get_description().find("(default " + option.default_value + ")"), std::string::npos)
            << command << " " << option.key << ": " << flag->get_description();
      }
    }
  };
  check(PosesArgs(), "poses");
  check(TrainArgs(), "train");
  check(EvalArgs(), "eval");
  check(RenderArgs(), "render");
  check(ExportArgs(), "export");
  check(RunArgs(), "run");
  check(OptionsArgs(), "options");
  EXPECT_EQ(FlagName("max_camera_isolation"), "--max-camera-isolation");
}

}  // namespace
}  // namespace nerf
