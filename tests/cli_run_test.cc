// `nerf run` end to end on the embedded fern photos with a short budget: poses, training, video.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/browser_check.h"
#include "tests/cli_helpers.h"
#include "util/atomic_file.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

TEST(CliRun, MakesAVideoAReportAndAScene) {
  const fs::path out = fs::temp_directory_path() / "nerf_cli_run_test";
  fs::remove_all(out);
  const CommandResult r = RunCommand(NerfBinary() + " run " + std::string(NERF_DATASETS_DIR) + "/fern/images -o " +
                                     out.string() + " --minutes 1 --frames 6 --video-scale 1 --sift-size 640 --max-features 2048"
                                     " --export-views 4 --mesh-resolution 128");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("Video: " + (out / "video_rgb.mp4").string()), std::string::npos) << r.output;
  const CommandResult probe = RunCommand("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                         "stream=width,height,nb_read_frames -of csv=p=0 " +
                                         (out / "video_rgb.mp4").string());
  EXPECT_EQ(probe.output, "504,378,6\n");  // images_2 of the 1008x756 photos: NeRF's LLFF resolution
  EXPECT_TRUE(fs::exists(out / "video_disparity.mp4"));
  EXPECT_TRUE(fs::exists(out / "export" / "mesh.ply"));
  EXPECT_TRUE(fs::exists(out / "export" / "points.ply"));
  EXPECT_TRUE(fs::exists(out / "viewer" / "index.html"));
  EXPECT_TRUE(fs::exists(out / "scene" / "poses_bounds.npy"));
  EXPECT_TRUE(fs::exists(out / "scene" / "colmap" / "report.json"));
  EXPECT_TRUE(fs::exists(out / "train" / "report" / "psnr_vs_time.png"));
  const std::string csv = ReadFileToString((out / "train" / "report" / "metrics.csv").string());
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 2);
  EXPECT_NE(r.output.find("space              ndc"), std::string::npos) << r.output;
  // nerf run ends training once the held-out curve is flat, and says so.
  EXPECT_NE(r.output.find("preset             nerf run"), std::string::npos) << r.output;
  EXPECT_EQ(nlohmann::json::parse(ReadFileToString((out / "train" / "config.json").string()))["stop_when_flat_minutes"],
            1);

  // The report page, printed last, opens in a real browser: no console errors, every picture and
  // the video loaded (the page's own check says so), and the screenshot shows something.
  const fs::path page = out / "index.html";
  EXPECT_NE(r.output.find("Report: " + page.string() + "\n"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.substr(r.output.rfind("Report: ")), "Report: " + page.string() + "\n");
  ASSERT_TRUE(fs::exists(page));
  const std::string html = ReadFileToString(page.string());
  for (const std::string& part : {"<video", "video_rgb.mp4", "psnr_vs_time.png", "cameras.png", "progress_",
                                  "heldout_", "Scene setup", "poses: ", "peak memory"}) {
    EXPECT_NE(html.find(part), std::string::npos) << part;
  }
  EXPECT_EQ(html.find("http"), std::string::npos) << "the page links outside itself";
  // Every link and source on both pages (the run's and the training's) names a file that is there.
  for (const fs::path& linking : {page, out / "train" / "report" / "index.html"}) {
    const std::string text = ReadFileToString(linking.string());
    const std::regex reference(R"re((href|src)="([^"#]+)")re");
    int links = 0;
    for (auto it = std::sregex_iterator(text.begin(), text.end(), reference); it != std::sregex_iterator(); ++it) {
      EXPECT_TRUE(fs::exists(linking.parent_path() / (*it)[2].str())) << linking << " links " << (*it)[2];
      ++links;
    }
    EXPECT_GT(links, 5) << linking;
  }
  for (const std::string& part : {"viewer/index.html", "export/mesh.ply", "export/points.ply"}) {
    EXPECT_NE(html.find(part), std::string::npos) << part;
  }
  ASSERT_FALSE(ChromiumBinary().empty()) << "Chromium is needed for this test: bash scripts/install-deps.sh";
  const BrowserResult browser = LoadInBrowser(page, out / "browser");
  ASSERT_TRUE(browser.ran) << browser.log;
  for (const std::string& line : browser.console) {
    EXPECT_EQ(line.find("rror"), std::string::npos) << line;  // Error / error
    EXPECT_EQ(line.find("Failed"), std::string::npos) << line;
  }
  EXPECT_NE(browser.dom.find("data-broken=\"0\""), std::string::npos) << browser.dom.substr(browser.dom.rfind("load-status") - 40, 400);
  const cv::Mat shot = cv::imread(browser.screenshot.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(shot.empty());
  cv::Scalar mean, deviation;
  cv::meanStdDev(shot, mean, deviation);
  EXPECT_GT(deviation[0], 20.0) << "blank screenshot";
  EXPECT_GT(cv::countNonZero(shot < 200), shot.total() / 50) << "almost nothing drawn";
}

}  // namespace
}  // namespace nerf
