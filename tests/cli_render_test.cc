// `nerf render` beyond one video: a camera-path file written and read back, render shards in two
// processes assembled into the videos, larger renders, and its answers to bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/cli_helpers.h"
#include "util/atomic_file.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

const std::string kLego = std::string(NERF_DATASETS_DIR) + "/lego_small";

std::string Bytes(const fs::path& path) { return ReadFileToString(path.string()); }

void ExpectSameFrames(const fs::path& a, const fs::path& b, int n) {
  for (int i = 0; i < n; ++i) {
    char rgb[32], disparity[32];
    std::snprintf(rgb, sizeof(rgb), "rgb_%05d.png", i);
    std::snprintf(disparity, sizeof(disparity), "disparity_%05d.tif", i);
    ASSERT_TRUE(fs::exists(a / rgb)) << a / rgb;
    ASSERT_TRUE(fs::exists(b / rgb)) << b / rgb;
    EXPECT_TRUE(Bytes(a / rgb) == Bytes(b / rgb)) << a / rgb << " and " << b / rgb << " differ";
    EXPECT_TRUE(Bytes(a / disparity) == Bytes(b / disparity)) << a / disparity << " and " << b / disparity << " differ";
  }
}

// One test (each ctest entry is its own process): train once, then render every way.
TEST(CliRender, PathFilesShardsAndAssembly) {
  const fs::path dir = MakeTestTempDir();
  const std::string nerf = NerfBinary();
  const CommandResult train =
      RunCommand(nerf + " train --data " + kLego + " -o " + (dir / "train").string() + " --steps 60 --seed 1");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  const std::string checkpoint = " --checkpoint " + (dir / "train" / "final.ckpt").string();

  // The whole render, with its frames; auto says what it chose.
  const CommandResult whole =
      RunCommand(nerf + " render" + checkpoint + " --frames 6 --png -o " + (dir / "whole").string());
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_NE(whole.output.find("Camera path: circle (6 frames): a synthetic scene"), std::string::npos) << whole.output;
  EXPECT_NE(whole.output.find(" s per frame"), std::string::npos) << whole.output;
  EXPECT_TRUE(fs::exists(dir / "whole" / "camera_path.json"));

  // --write-path writes the path and renders nothing; that file renders the same frames.
  const std::string path_file = (dir / "edited" / "camera_path.json").string();
  fs::create_directories(dir / "edited");
  const CommandResult written = RunCommand(nerf + " render" + checkpoint + " --frames 6 --write-path " + path_file);
  ASSERT_EQ(written.exit_code, 0) << written.output;
  EXPECT_FALSE(fs::exists(dir / "edited" / "video_rgb.mp4"));
  const auto json = nlohmann::json::parse(ReadFileToString(path_file));
  EXPECT_EQ(json["camera_path"].size(), 6u);
  EXPECT_EQ(json["render_width"], 100);
  EXPECT_TRUE(Bytes(path_file) == Bytes(dir / "whole" / "camera_path.json"));
  const CommandResult from_file =
      RunCommand(nerf + " render" + checkpoint + " --path " + path_file + " --png -o " + (dir / "from_file").string());
  ASSERT_EQ(from_file.exit_code, 0) << from_file.output;
  ExpectSameFrames(dir / "whole" / "frames", dir / "from_file" / "frames", 6);

  // Two shards in two processes at once, then assembled: the same frames and the same videos.
  const fs::path shards = dir / "shards";
  const pid_t first = StartInBackground(nerf + " render" + checkpoint + " --frames 6 --frames-range 0:3 -o " +
                                        shards.string() + " > " + (dir / "shard0.log").string() + " 2>&1");
  const pid_t second = StartInBackground(nerf + " render" + checkpoint + " --frames 6 --frames-range 3:6 -o " +
                                         shards.string() + " > " + (dir / "shard1.log").string() + " 2>&1");
  int status0 = -1, status1 = -1;
  waitpid(first, &status0, 0);
  waitpid(second, &status1, 0);
  ASSERT_EQ(WEXITSTATUS(status0), 0) << ReadFileToString((dir / "shard0.log").string());
  ASSERT_EQ(WEXITSTATUS(status1), 0) << ReadFileToString((dir / "shard1.log").string());
  EXPECT_FALSE(fs::exists(shards / "video_rgb.mp4"));
  ExpectSameFrames(dir / "whole" / "frames", shards / "frames", 6);
  const CommandResult assembled =
      RunCommand(nerf + " render --assemble " + (shards / "frames").string() + " -o " + (dir / "assembled").string());
  ASSERT_EQ(assembled.exit_code, 0) << assembled.output;
  EXPECT_TRUE(Bytes(dir / "assembled" / "video_rgb.mp4") == Bytes(dir / "whole" / "video_rgb.mp4"));
  EXPECT_TRUE(Bytes(dir / "assembled" / "video_disparity.mp4") == Bytes(dir / "whole" / "video_disparity.mp4"));

  // Larger than training: twice the size, the time per frame printed.
  const CommandResult large =
      RunCommand(nerf + " render" + checkpoint + " --frames 1 --scale 2 --path capture -o " + (dir / "large").string());
  ASSERT_EQ(large.exit_code, 0) << large.output;
  EXPECT_NE(large.output.find("Rendered 1 frames of 200x200 in"), std::string::npos) << large.output;

  // Bad input: named, non-zero, nothing written.
  auto expect_refused = [&](const std::string& args, const std::string& message) {
    const CommandResult result = RunCommand(nerf + " render" + args);
    EXPECT_NE(result.exit_code, 0) << args;
    EXPECT_NE(result.output.find(message), std::string::npos) << args << "\n" << result.output;
  };
  expect_refused(checkpoint + " --frames 6 --frames-range 4:9 -o " + (dir / "bad").string(),
                 "--frames-range: 4:9 is outside the path: it has 6 frames");
  expect_refused(checkpoint + " --frames 6 --frames-range 3 -o " + (dir / "bad").string(), "expected A:B");
  fs::remove(shards / "frames" / "rgb_00004.png");
  expect_refused(" --assemble " + (shards / "frames").string() + " -o " + (dir / "bad").string(),
                 "frame 4 is missing (rgb_00004.png)");
  std::ofstream(dir / "bad_path.json") << R"({"render_width": 8, "render_height": 8, "camera_path": [
      {"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 200}]})";
  expect_refused(checkpoint + " --path " + (dir / "bad_path.json").string() + " -o " + (dir / "bad").string(),
                 "bad_path.json: camera_path[0].fov: expected a vertical field of view in degrees in (0, 180)");
  expect_refused(checkpoint + " --path nowhere.json -o " + (dir / "bad").string(), "nowhere.json");
  expect_refused(" --assemble " + (shards / "frames").string() + checkpoint + " -o " + (dir / "bad").string(),
                 "--checkpoint does not apply");
  EXPECT_FALSE(fs::exists(dir / "bad" / "video_rgb.mp4"));
}

}  // namespace
}  // namespace nerf
