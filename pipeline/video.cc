#include "pipeline/video.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <vector>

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

VideoWriter::VideoWriter(const std::string& path, int width, int height, int fps)
    : path_(path), width_(width), height_(height) {
  codec_ = ChooseVideoCodec();
  const fs::path target(path);
  temp_path_ = (target.parent_path() / ("." + target.stem().string() + ".tmp.mp4")).string();
  const std::string quality = codec_ == "libx264" ? "-crf 18 -preset medium" : "-q:v 3";
  const std::string command =
      StrCat("ffmpeg -hide_banner -loglevel error -y -f rawvideo -pix_fmt rgb24 -s ", width, "x", height,
             " -r ", fps, " -i - -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' -c:v ", codec_, " ", quality,
             " -pix_fmt yuv420p -movflags +faststart '", temp_path_, "'");
  pipe_ = popen(command.c_str(), "w");
  if (!pipe_) throw InputError(StrCat(path, ": cannot start ffmpeg"));
}

VideoWriter::~VideoWriter() {
  if (pipe_) {
    pclose(pipe_);
    std::error_code ignored;
    fs::remove(temp_path_, ignored);
  }
}

void VideoWriter::AddFrame(const Image& rgb) {
  std::vector<unsigned char> bytes(static_cast<size_t>(width_) * height_ * 3);
  for (size_t i = 0; i < bytes.size(); ++i) {
    const int channel = i % 3;
    const size_t pixel = i / 3;
    const float v = rgb.pixels[pixel * rgb.channels + channel];
    bytes[i] = static_cast<unsigned char>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
  }
  if (fwrite(bytes.data(), 1, bytes.size(), pipe_) != bytes.size()) {
    throw InputError(StrCat(path_, ": ffmpeg stopped accepting frames"));
  }
}

void VideoWriter::Finish() {
  const int status = pclose(pipe_);
  pipe_ = nullptr;
  if (status != 0) {
    std::error_code ignored;
    fs::remove(temp_path_, ignored);
    throw InputError(StrCat(path_, ": ffmpeg failed (exit status ", WEXITSTATUS(status), ")"));
  }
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
