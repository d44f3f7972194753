#include "pipeline/frame_files.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <set>

#include "pipeline/video.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

std::string RgbFrameName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb_%05d.png", index);
  return name;
}

std::string DisparityFrameName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "disparity_%05d.tif", index);
  return name;
}

Image QuantizedRgb(const Image& rgb) {
  Image out(rgb.width, rgb.height, 3);
  const size_t pixels = static_cast<size_t>(rgb.width) * rgb.height;
  for (size_t p = 0; p < pixels; ++p) {
    for (int c = 0; c < 3; ++c) {
      const float v = std::clamp(rgb.pixels[p * rgb.channels + c], 0.0f, 1.0f);
      out.pixels[3 * p + c] = std::floor(v * 255.0f + 0.5f) / 255.0f;
    }
  }
  return out;
}

void WriteFrameFiles(const std::string& dir, int index, const Image& quantized_rgb,
                     const std::vector<float>& disparity) {
  WriteImage((fs::path(dir) / RgbFrameName(index)).string(), quantized_rgb);
  Image disparity_image(quantized_rgb.width, quantized_rgb.height, 1);
  disparity_image.pixels = disparity;
  WriteImageFloat((fs::path(dir) / DisparityFrameName(index)).string(), disparity_image);
}

int CountFrameFiles(const std::string& dir) {
  CheckInput(fs::is_directory(dir), dir, "not a folder of rendered frames");
  std::set<int> rgb, disparity;
  const std::regex rgb_name(R"(rgb_(\d+)\.png)"), disparity_name(R"(disparity_(\d+)\.tif)");
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    std::smatch match;
    if (std::regex_match(name, match, rgb_name)) rgb.insert(std::stoi(match[1]));
    if (std::regex_match(name, match, disparity_name)) disparity.insert(std::stoi(match[1]));
  }
  CheckInput(!rgb.empty(), dir, "holds no rendered frames (", RgbFrameName(0), ", ", RgbFrameName(1),
             ", ... from nerf render --png or --frames-range)");
  const int n = *rgb.rbegin() + 1;
  for (int i = 0; i < n; ++i) {
    CheckInput(rgb.count(i), dir, "frame ", i, " is missing (", RgbFrameName(i), "): the frames are not 0 to ", n - 1,
               " without gaps; render the missing range with --frames-range");
    CheckInput(disparity.count(i), dir, "frame ", i, " has no ", DisparityFrameName(i));
  }
  CheckInput(static_cast<int>(disparity.size()) == n, dir, "holds disparity frames beyond the last colour frame ",
             n - 1);
  return n;
}

Image ReadRgbFrame(const std::string& dir, int index) {
  return ReadImage((fs::path(dir) / RgbFrameName(index)).string());
}

std::vector<float> ReadDisparityFrame(const std::string& dir, int index, int width, int height) {
  const std::string path = (fs::path(dir) / DisparityFrameName(index)).string();
  const Image image = ReadImage(path);
  CheckInput(image.width == width && image.height == height, path, "is ", image.width, "x", image.height,
             ", the colour frames ", width, "x", height);
  std::vector<float> disparity(static_cast<size_t>(width) * height);
  for (size_t p = 0; p < disparity.size(); ++p) disparity[p] = image.pixels[p * image.channels];
  return disparity;
}

void WriteDisparityVideo(const std::string& path, const std::vector<std::vector<float>>& disparities, int width,
                         int height, int fps) {
  std::vector<float> all;
  for (const auto& d : disparities) all.insert(all.end(), d.begin(), d.end());
  std::sort(all.begin(), all.end());
  const float lo = all[all.size() / 100], hi = all[all.size() * 99 / 100];
  VideoWriter video(path, width, height, fps);
  for (const auto& d : disparities) video.AddFrame(ColourMapDisparity(d.data(), width, height, lo, hi));
  video.Finish();
}

}  // namespace nerf
