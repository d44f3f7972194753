// Frames from a video (the sharpest of each window) and the matcher chosen from the photos' count
// and order, on rendered views of the synthetic planes scene; then poses recovered from a video.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "datasets/llff_loader.h"
#include "sfm/matcher_choice.h"
#include "sfm/pose_pipeline.h"
#include "sfm/synthetic_scene_test_util.h"
#include "sfm/video_frames.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// A smooth sweep in front of the planes: frame i of n.
Eigen::Matrix4d SweepCamera(int i, int n) {
  const double a = static_cast<double>(i) / (n - 1);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(0.25 * (a - 0.5), Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.block<3, 1>(0, 3) = Eigen::Vector3d(1.2 * (a - 0.5), 0.1 * std::sin(3 * a), 0.3 * a);
  return pose;
}

// Writes n frames of the sweep as PNGs (frame_000.png, ...); returns their paths.
std::vector<std::string> WriteSweep(const fs::path& dir, int n, int width, int height) {
  fs::create_directories(dir);
  std::vector<std::string> paths;
  for (int i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03d.png", i);
    paths.push_back((dir / name).string());
    WriteImage(paths.back(), RenderPlanes(SweepCamera(i, n), width, height, 0.875 * width));
  }
  return paths;
}

void MakeVideo(const fs::path& frames_dir, const fs::path& video) {
  const std::string command = "ffmpeg -v error -y -framerate 10 -i " + (frames_dir / "frame_%03d.png").string() +
                              " -c:v libx264 -crf 12 -pix_fmt yuv420p " + video.string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
}

TEST(MatcherChoice, FollowsTheCountAndTheOrderOfThePhotos) {
  const fs::path dir = MakeTestTempDir();
  const std::vector<std::string> ordered = WriteSweep(dir / "sweep", 48, 160, 120);
  MatcherChoiceOptions options;
  const MatcherChoice in_order = ChooseMatcher(ordered, false, options);
  EXPECT_EQ(in_order.matcher, "sequential") << in_order.reason;
  EXPECT_LT(in_order.order_score, options.max_ordered_score);
  EXPECT_TRUE(in_order.capture_order);
  std::vector<std::string> shuffled = ordered;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(4));
  const MatcherChoice no_order = ChooseMatcher(shuffled, false, options);
  EXPECT_EQ(no_order.matcher, "vocab_tree") << no_order.reason;
  EXPECT_GT(no_order.order_score, options.max_ordered_score);
  EXPECT_NE(no_order.reason.find("no capture order"), std::string::npos);
  EXPECT_FALSE(no_order.capture_order);
  // Few photos: every pair; a video's frames: in order by construction; an explicit request wins.
  EXPECT_EQ(ChooseMatcher(std::vector<std::string>(shuffled.begin(), shuffled.begin() + 40), false, options).matcher,
            "exhaustive");
  EXPECT_EQ(ChooseMatcher(shuffled, true, options).matcher, "sequential");
  EXPECT_TRUE(ChooseMatcher(shuffled, true, options).capture_order);  // a video's frames
  options.requested = "exhaustive";
  EXPECT_EQ(ChooseMatcher(shuffled, false, options).reason, "set by option");
  options.requested = "bogus";
  EXPECT_INPUT_ERROR(ChooseMatcher(shuffled, false, options), "expected auto, exhaustive, sequential or vocab_tree");
}

TEST(VideoFrames, KeepsTheSharpestFrameOfEachWindow) {
  const fs::path dir = MakeTestTempDir();
  // 30 frames in windows of 3; in each window one frame is sharp, the others blurred.
  const std::vector<std::string> sharp = WriteSweep(dir / "sharp", 30, 320, 240);
  fs::create_directories(dir / "mixed");
  for (int i = 0; i < 30; ++i) {
    cv::Mat frame = cv::imread(sharp[i]);
    const bool keep_sharp = i % 3 == (i / 3) % 3;  // the sharp one moves within its window
    if (!keep_sharp) cv::GaussianBlur(frame, frame, cv::Size(0, 0), 2.5);
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03d.png", i);
    cv::imwrite((dir / "mixed" / name).string(), frame);
  }
  MakeVideo(dir / "mixed", dir / "clip.mp4");
  VideoFrameOptions options;
  options.target_frames = 10;
  const ExtractedFrames frames = ExtractVideoFrames((dir / "clip.mp4").string(), (dir / "out").string(), options);
  EXPECT_EQ(frames.decoded_frames, 30);
  ASSERT_EQ(frames.paths.size(), 10u);
  EXPECT_TRUE(std::is_sorted(frames.paths.begin(), frames.paths.end()));
  for (int w = 0; w < 10; ++w) {
    // The kept frame is the sharp original of its window (up to the video's compression).
    const cv::Mat kept = cv::imread(frames.paths[w]);
    double best = 1e9;
    int best_index = -1;
    for (int i = 3 * w; i < 3 * w + 3; ++i) {
      const double error = cv::norm(kept, cv::imread((dir / "mixed" / fs::path(sharp[i]).filename()).string()), cv::NORM_L2);
      if (error < best) best = error, best_index = i;
    }
    EXPECT_EQ(best_index % 3, w % 3) << "window " << w;
  }
}

// A walk that stands still for a while (frames 10 to 19 are one view) and shakes for three frames
// (22 to 24 blurred): the still frames after the first and the shaken ones are dropped and counted,
// and the frames kept are renumbered in order.
TEST(VideoFrames, DropsRepeatedAndBlurredFramesWithACount) {
  const fs::path dir = MakeTestTempDir();
  const std::vector<std::string> sweep = WriteSweep(dir / "sweep", 30, 320, 240);
  fs::create_directories(dir / "walk");
  for (int i = 0; i < 30; ++i) {
    cv::Mat frame = cv::imread(sweep[i >= 10 && i < 20 ? 10 : i]);
    if (i >= 22 && i < 25) cv::GaussianBlur(frame, frame, cv::Size(0, 0), 4.0);
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03d.png", i);
    cv::imwrite((dir / "walk" / name).string(), frame);
  }
  MakeVideo(dir / "walk", dir / "walk.mp4");
  VideoFrameOptions options;
  options.target_frames = 30;  // every frame is its own window
  const ExtractedFrames frames = ExtractVideoFrames((dir / "walk.mp4").string(), (dir / "out").string(), options);
  EXPECT_EQ(frames.decoded_frames, 30);
  EXPECT_EQ(frames.dropped_duplicates, 9);
  EXPECT_EQ(frames.dropped_blurred, 3);
  ASSERT_EQ(frames.paths.size(), 18u);
  EXPECT_EQ(fs::path(frames.paths.back()).filename(), "frame_00017.jpg");
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir / "out")) files += entry.is_regular_file();
  EXPECT_EQ(files, 18u);  // the dropped ones are gone, and no provisional names are left
  // The kept frame after the still stretch is frame 20's view: nearer it than its neighbours.
  const cv::Mat after = cv::imread(frames.paths[11]);
  auto distance = [&](const char* name) { return cv::norm(after, cv::imread((dir / "walk" / name).string()), cv::NORM_L1); };
  EXPECT_LT(distance("frame_020.png"), distance("frame_019.png"));
  EXPECT_LT(distance("frame_020.png"), distance("frame_021.png"));

  // A video of one still view has too few distinct frames, and says why.
  fs::create_directories(dir / "still");
  for (int i = 0; i < 20; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03d.png", i);
    fs::copy_file(sweep[5], dir / "still" / name);
  }
  MakeVideo(dir / "still", dir / "still.mp4");
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "still.mp4").string(), (dir / "out").string(), {}),
                     "still.mp4: only 1 distinct sharp frames (19 repeated the frame before: the camera stood still");
}

TEST(VideoFrames, NamesUnreadableAndTooShortVideos) {
  const fs::path dir = MakeTestTempDir();
  std::ofstream(dir / "garbage.mp4") << "not a video at all";
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "garbage.mp4").string(), (dir / "out").string(), {}),
                     "garbage.mp4: cannot open video");
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "missing.mp4").string(), (dir / "out").string(), {}),
                     "video file not found");
  WriteSweep(dir / "few", 5, 160, 120);
  MakeVideo(dir / "few", dir / "short.mp4");
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "short.mp4").string(), (dir / "out").string(), {}),
                     "short.mp4: has 5 frame(s); a video needs at least 10");
  // Sound and no picture.
  const std::string audio = "ffmpeg -v error -y -f lavfi -i sine=frequency=440:duration=2 " + (dir / "audio.mp4").string();
  ASSERT_EQ(std::system(audio.c_str()), 0) << audio;
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "audio.mp4").string(), (dir / "out").string(), {}),
                     "audio.mp4: cannot open video");
  // Cut in half: with the index at the end (ffmpeg's default) nothing can be opened; with it at the
  // front, the frames before the cut are decoded and the count listed says that more were meant.
  WriteSweep(dir / "long", 40, 160, 120);
  MakeVideo(dir / "long", dir / "long.mp4");
  const std::string front = "ffmpeg -v error -y -i " + (dir / "long.mp4").string() +
                            " -c copy -movflags +faststart " + (dir / "front.mp4").string();
  ASSERT_EQ(std::system(front.c_str()), 0) << front;
  for (const char* name : {"long", "front"}) {
    const std::string whole = ReadFileToString((dir / (std::string(name) + ".mp4")).string());
    std::ofstream(dir / (std::string(name) + "_cut.mp4"), std::ios::binary) << whole.substr(0, whole.size() * 6 / 10);
  }
  EXPECT_INPUT_ERROR(ExtractVideoFrames((dir / "long_cut.mp4").string(), (dir / "out").string(), {}),
                     "long_cut.mp4: cannot open video");
  const ExtractedFrames cut = ExtractVideoFrames((dir / "front_cut.mp4").string(), (dir / "out").string(), {});
  EXPECT_EQ(cut.listed_frames, 40);
  EXPECT_GE(cut.decoded_frames, 10);
  EXPECT_LT(cut.decoded_frames, 36);
}

TEST(PosePipeline, PosesFromAVideo) {
  const fs::path dir = MakeTestTempDir();
  WriteSweep(dir / "frames", 40, 480, 360);
  MakeVideo(dir / "frames", dir / "walk.mp4");
  PosePipelineOptions options;
  options.video.target_frames = 15;
  options.matcher.max_exhaustive = 10;  // so that the frames take the sequential matcher with loop detection
  const PosePipelineReport report = RecoverPoses((dir / "walk.mp4").string(), (dir / "scene").string(), options);
  EXPECT_TRUE(report.from_video);
  EXPECT_EQ(report.n_images, 15u);
  EXPECT_GE(report.n_registered, 14u);
  EXPECT_EQ(report.matcher.matcher, "sequential");
  const Scene scene = LoadLlffScene((dir / "scene").string());
  EXPECT_EQ(scene.views.size(), report.n_registered);
  EXPECT_EQ(scene.views.front().camera.width, 480);
  EXPECT_TRUE(fs::exists(dir / "scene" / "video_frames" / "frame_00000.jpg"));
}

}  // namespace
}  // namespace nerf
