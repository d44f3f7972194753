#include "sfm/video_frames.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/stop_request.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

double Sharpness(const cv::Mat& frame) {
  cv::Mat grey, small, laplacian;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  const double scale = std::min(1.0, 640.0 / grey.cols);
  if (scale < 1) {
    cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  } else {
    small = grey;
  }
  cv::Laplacian(small, laplacian, CV_64F);
  cv::Scalar mean, deviation;
  cv::meanStdDev(laplacian, mean, deviation);
  return deviation[0] * deviation[0];
}

}  // namespace

void VideoFrameOptions::Check() const {
  if (target_frames < 3) throw InputError("video target_frames must be >= 3");
  if (min_frames < 3) throw InputError("video min_frames must be >= 3");
  if (!(blurred_fraction >= 0 && blurred_fraction < 1)) throw InputError("video blurred_fraction must be in [0, 1)");
  if (!(duplicate_difference >= 0 && duplicate_difference < 1)) {
    throw InputError("video duplicate_difference must be in [0, 1)");
  }
}

bool HasVideoExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".mp4" || ext == ".mov" || ext == ".m4v" || ext == ".avi" || ext == ".mkv" || ext == ".webm";
}

namespace {

// One window's best frame, written under a provisional name until the drops are decided.
struct Candidate {
  std::string path;
  double sharpness = 0;
  cv::Mat thumbnail;  // grey, 64 px wide, CV_32F in [0, 1]
};

cv::Mat Thumbnail(const cv::Mat& frame) {
  cv::Mat grey, small, values;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  const int width = 64, height = std::max(1, static_cast<int>(std::lround(64.0 * frame.rows / frame.cols)));
  cv::resize(grey, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  small.convertTo(values, CV_32F, 1.0 / 255);
  return values;
}

double MeanAbsoluteDifference(const cv::Mat& a, const cv::Mat& b) { return cv::mean(cv::abs(a - b))[0]; }

// Drops blurred and repeated candidates (files removed, counts in *result) and names the rest
// frame_00000.jpg, ... in order.
void KeepDistinctSharpFrames(const std::vector<Candidate>& candidates, const std::string& out_dir,
                             const VideoFrameOptions& options, ExtractedFrames* result) {
  std::vector<double> sharpness;
  for (const Candidate& c : candidates) sharpness.push_back(c.sharpness);
  std::nth_element(sharpness.begin(), sharpness.begin() + sharpness.size() / 2, sharpness.end());
  const double blurred_below = options.blurred_fraction * sharpness[sharpness.size() / 2];
  const Candidate* last_kept = nullptr;
  for (const Candidate& c : candidates) {
    bool keep = true;
    if (c.sharpness < blurred_below) {
      ++result->dropped_blurred;
      keep = false;
    } else if (last_kept && MeanAbsoluteDifference(c.thumbnail, last_kept->thumbnail) < options.duplicate_difference) {
      ++result->dropped_duplicates;
      keep = false;
    }
    if (!keep) {
      fs::remove(c.path);
      continue;
    }
    last_kept = &c;
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05zu.jpg", result->paths.size());
    const std::string path = (fs::path(out_dir) / name).string();
    fs::rename(c.path, path);
    result->paths.push_back(path);
  }
}

}  // namespace

ExtractedFrames ExtractVideoFrames(const std::string& video_path, const std::string& out_dir,
                                   const VideoFrameOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  CheckInput(fs::is_regular_file(video_path), video_path, "video file not found");
  cv::VideoCapture capture(video_path, cv::CAP_FFMPEG);
  CheckInput(capture.isOpened(), video_path, "cannot open video (not a video, or a codec FFmpeg cannot decode)");
  capture.set(cv::CAP_PROP_ORIENTATION_AUTO, 1);  // phones store portrait clips rotated
  ExtractedFrames result;
  result.fps = capture.get(cv::CAP_PROP_FPS);
  // The container's frame count is an estimate for some formats; the windows follow it, and a
  // shorter stream just ends the last window early.
  const double reported = capture.get(cv::CAP_PROP_FRAME_COUNT);
  result.listed_frames = static_cast<int>(reported);
  CheckInput(reported >= options.min_frames, video_path, "has ", static_cast<long long>(reported),
             " frame(s); a video needs at least ", options.min_frames, " (a few seconds around the subject)");
  const int windows = std::min<int>(options.target_frames, static_cast<int>(reported));
  const double window_length = reported / windows;

  fs::remove_all(out_dir);
  fs::create_directories(out_dir);
  std::vector<Candidate> candidates;
  cv::Mat frame, best;
  double best_sharpness = -1;
  int window = 0;
  auto flush = [&] {
    if (best.empty()) return;
    char name[32];
    std::snprintf(name, sizeof(name), "candidate_%05zu.jpg", candidates.size());
    const std::string path = (fs::path(out_dir) / name).string();
    std::vector<unsigned char> bytes;  // as bytes, so that a full disk is reported (see scene_images.cc)
    if (!cv::imencode(".jpg", best, bytes, {cv::IMWRITE_JPEG_QUALITY, 95})) {
      throw InputError(StrCat(path, ": cannot encode frame"));
    }
    WriteStringAtomically(path, std::string(bytes.begin(), bytes.end()));
    candidates.push_back({path, best_sharpness, Thumbnail(best)});
    best.release();
    best_sharpness = -1;
  };
  while (capture.read(frame)) {
    if (StopRequested()) {
      fs::remove_all(out_dir);
      throw Interrupted(StrCat(video_path, ": stopped while extracting frames; the frames so far were removed"));
    }
    CheckInput(!frame.empty() && frame.channels() == 3, video_path, "frame ", result.decoded_frames,
               " cannot be decoded as colour");
    const int frame_window = std::min(windows - 1, static_cast<int>(result.decoded_frames / window_length));
    if (frame_window != window) {
      flush();
      window = frame_window;
    }
    const double sharpness = Sharpness(frame);
    if (sharpness > best_sharpness) {
      best_sharpness = sharpness;
      frame.copyTo(best);
    }
    ++result.decoded_frames;
  }
  flush();
  CheckInput(result.decoded_frames >= options.min_frames, video_path, "only ", result.decoded_frames,
             " frame(s) could be decoded; a video needs at least ", options.min_frames);
  KeepDistinctSharpFrames(candidates, out_dir, options, &result);
  CheckInput(static_cast<int>(result.paths.size()) >= options.min_frames, video_path, "only ", result.paths.size(),
             " distinct sharp frames (", result.dropped_duplicates, " repeated the frame before: the camera stood still; ",
             result.dropped_blurred, " blurred); a video needs at least ", options.min_frames,
             ": film a walk around the subject");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace nerf
