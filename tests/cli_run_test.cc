// `nerf run` end to end on the embedded fern photos with a short budget: poses, training, video.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/cli_helpers.h"
#include "util/atomic_file.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

TEST(CliRun, MakesAVideoAReportAndAScene) {
  const fs::path out = fs::temp_directory_path() / "nerf_cli_run_test";
  fs::remove_all(out);
  const CommandResult r = RunCommand(NerfBinary() + " run " + std::string(NERF_DATASETS_DIR) + "/fern/images -o " +
                                     out.string() + " --minutes 1 --frames 6 --video-scale 1 --sift-size 640 --max-features 2048");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("Video: " + (out / "video_rgb.mp4").string()), std::string::npos) << r.output;
  const CommandResult probe = RunCommand("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                         "stream=width,height,nb_read_frames -of csv=p=0 " +
                                         (out / "video_rgb.mp4").string());
  EXPECT_EQ(probe.output, "504,378,6\n");  // images_2 of the 1008x756 photos: NeRF's LLFF resolution
  EXPECT_TRUE(fs::exists(out / "video_disparity.mp4"));
  EXPECT_TRUE(fs::exists(out / "scene" / "poses_bounds.npy"));
  EXPECT_TRUE(fs::exists(out / "scene" / "colmap" / "report.json"));
  EXPECT_TRUE(fs::exists(out / "train" / "report" / "psnr_vs_time.png"));
  const std::string csv = ReadFileToString((out / "train" / "report" / "metrics.csv").string());
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 2);
  EXPECT_NE(r.output.find("ndc                on"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace nerf
