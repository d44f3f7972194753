#include "pipeline/video.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

std::string ChooseVideoCodec() {
  FILE* pipe = popen("ffmpeg -hide_banner -encoders 2>/dev/null", "r");
  if (!pipe) throw InputError("ffmpeg: cannot run it; install it with: apt-get install ffmpeg");
  std::string output;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) output.append(buffer, n);
  const int status = pclose(pipe);
  if (output.empty() || status != 0) {
    throw InputError("ffmpeg not found: install it with: apt-get install ffmpeg");
  }
  return output.find("libx264") != std::string::npos ? "libx264" : "mpeg4";
}

int CountVideoFrames(const std::string& path) {
  FILE* pipe = popen(StrCat("ffprobe -v error -count_packets -select_streams v:0 -show_entries stream=nb_read_packets "
                            "-of csv=p=0 ", ShellQuote(path), " 2>/dev/null")
                         .c_str(),
                     "r");
  if (!pipe) return 0;
  char buffer[64] = {0};
  const bool read = fgets(buffer, sizeof(buffer), pipe) != nullptr;
  const int status = pclose(pipe);
  return read && status == 0 ? std::atoi(buffer) : 0;
}

VideoWriter::VideoWriter(const std::string& path, int width, int height, int fps)
    : path_(path), width_(width), height_(height) {
  codec_ = ChooseVideoCodec();
  const fs::path target(path);
  temp_path_ = (target.parent_path() / ("." + target.stem().string() + ".tmp.mp4")).string();
  log_path_ = (target.parent_path() / ("." + target.stem().string() + ".ffmpeg.log")).string();
  const std::string quality = codec_ == "libx264" ? "-crf 18 -preset medium" : "-q:v 3";
  const std::string command =
      StrCat("ffmpeg -hide_banner -loglevel error -nostdin -y -f rawvideo -pix_fmt rgb24 -s ", width, "x", height,
             " -r ", fps, " -i pipe:0 -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' -c:v ", codec_, " ", quality,
             " -pix_fmt yuv420p -movflags +faststart ", ShellQuote(temp_path_), " 2> ", ShellQuote(log_path_));
  ffmpeg_ = std::make_unique<ChildProcess>(command, StrCat(path, ": ffmpeg"), ChildProcess::Input::kPipe);
}

VideoWriter::~VideoWriter() {
  if (ffmpeg_) {
    ffmpeg_.reset();  // ends ffmpeg if it still runs
    RemoveTemporaries();
  }
}

void VideoWriter::RemoveTemporaries() {
  std::error_code ignored;
  fs::remove(temp_path_, ignored);
  fs::remove(log_path_, ignored);
}

void VideoWriter::Fail(const std::string& what) {
  std::string reason;
  try {
    reason = ReadFileToString(log_path_);
  } catch (const InputError&) {
  }
  while (!reason.empty() && (reason.back() == '\n' || reason.back() == '\r')) reason.pop_back();
  const size_t line = reason.rfind('\n');
  if (line != std::string::npos) reason = reason.substr(line + 1);
  ffmpeg_.reset();
  RemoveTemporaries();
  throw InputError(StrCat(path_, ": ", what, reason.empty() ? "" : StrCat(" (", reason, ")"),
                          "; no video written, the file as it was before is kept"));
}

void VideoWriter::AddFrame(const Image& rgb) {
  std::vector<unsigned char> bytes(static_cast<size_t>(width_) * height_ * 3);
  for (size_t i = 0; i < bytes.size(); ++i) {
    const int channel = i % 3;
    const size_t pixel = i / 3;
    const float v = rgb.pixels[pixel * rgb.channels + channel];
    bytes[i] = static_cast<unsigned char>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
  }
  if (!ffmpeg_->Write(bytes.data(), bytes.size())) {
    const int status = ffmpeg_->Wait();
    Fail(StrCat("ffmpeg stopped accepting frames (exit status ", status, ")"));
  }
  ++frames_;
}

void VideoWriter::Finish() {
  const int status = ffmpeg_->Wait();  // throws Interrupted on a stop; the destructor cleans up
  if (status != 0) Fail(StrCat("ffmpeg failed (exit status ", status, ")"));
  // ffmpeg exits 0 when writing its output fails at the end (a full disk: "Error writing trailer
  // ... File too large"), so an error line in its log fails too, and the file must hold every frame.
  if (fs::exists(log_path_) && fs::file_size(log_path_) > 0) Fail("ffmpeg failed");
  const int written = CountVideoFrames(temp_path_);
  if (written != frames_) Fail(StrCat("the encoded video holds ", written, " of the ", frames_, " frames"));
  ffmpeg_.reset();
  std::error_code ignored;
  fs::remove(log_path_, ignored);
  fs::rename(temp_path_, path_);
}

Image ColourMapDisparity(const float* disparity, int width, int height, float lo, float hi) {
  cv::Mat grey(height, width, CV_8UC1);
  const float range = std::max(1e-12f, hi - lo);
  for (int i = 0; i < width * height; ++i) {
    grey.data[i] = static_cast<unsigned char>(std::clamp((disparity[i] - lo) / range, 0.0f, 1.0f) * 255.0f);
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  Image out(width, height, 3);
  for (int i = 0; i < width * height; ++i) {
    for (int c = 0; c < 3; ++c) out.pixels[3 * i + c] = colour.data[3 * i + (2 - c)] / 255.0f;  // BGR
  }
  return out;
}

}  // namespace nerf
