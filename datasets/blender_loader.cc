#include "datasets/blender_loader.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "datasets/camera_conventions.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

Image HalveResolution(const Image& image) {
  Image half(image.width / 2, image.height / 2, image.channels);
  for (int y = 0; y < half.height; ++y) {
    for (int x = 0; x < half.width; ++x) {
      // Average in premultiplied colour so that transparent pixels do not bleed their colour.
      float alpha_sum = 0.0f;
      float colour[4] = {0, 0, 0, 0};
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const float alpha = image.channels == 4 ? image.at(2 * x + dx, 2 * y + dy, 3) : 1.0f;
          alpha_sum += alpha;
          for (int c = 0; c < 3; ++c) colour[c] += alpha * image.at(2 * x + dx, 2 * y + dy, c);
        }
      }
      for (int c = 0; c < 3; ++c) half.at(x, y, c) = alpha_sum > 0 ? colour[c] / alpha_sum : 0.0f;
      if (image.channels == 4) half.at(x, y, 3) = alpha_sum / 4.0f;
    }
  }
  return half;
}

Eigen::Matrix4d ParseMatrix(const json& value, const std::string& where) {
  CheckInput(value.is_array() && value.size() == 4, where, "transform_matrix must be a 4x4 array (",
             value.is_array() ? StrCat(value.size(), " rows") : std::string("not an array"), ")");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 4; ++r) {
    CheckInput(value[r].is_array() && value[r].size() == 4, where,
               "transform_matrix must be a 4x4 array");
    for (int c = 0; c < 4; ++c) {
      CheckInput(value[r][c].is_number(), where, "transform_matrix has a non-number entry");
      m(r, c) = value[r][c].get<double>();
    }
  }
  CheckInput(m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9), where,
             "transform_matrix's last row must be 0 0 0 1");
  CheckRotation(m, where);
  return m;
}

}  // namespace

BlenderTransforms ParseBlenderTransforms(const std::string& text, const std::string& path) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(StrCat(path, ": invalid JSON (", e.what(), ")"));
  }
  CheckInput(root.is_object() && root.contains("camera_angle_x") && root["camera_angle_x"].is_number(),
             path, "missing number 'camera_angle_x'");
  CheckInput(root.contains("frames") && root["frames"].is_array() && !root["frames"].empty(), path,
             "has no frames");
  BlenderTransforms transforms;
  transforms.camera_angle_x = root["camera_angle_x"].get<double>();
  CheckInput(transforms.camera_angle_x > 0 && transforms.camera_angle_x < M_PI, path, "camera_angle_x out of range");
  const json& frames = root["frames"];
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& frame = frames[i];
    const std::string where = StrCat(path, " frame ", i);
    CheckInput(frame.is_object() && frame.contains("file_path") && frame["file_path"].is_string(),
               where, "missing 'file_path'");
    CheckInput(frame.contains("transform_matrix"), where, "missing 'transform_matrix'");
    BlenderFrame parsed;
    parsed.file_path = frame["file_path"].get<std::string>();
    if (fs::path(parsed.file_path).extension().empty()) parsed.file_path += ".png";
    parsed.world_from_cam = WorldFromCamFromOpenGl(ParseMatrix(frame["transform_matrix"], where));
    transforms.frames.push_back(std::move(parsed));
  }
  return transforms;
}

namespace {

void LoadSplit(const std::string& scene_dir, Split split, const BlenderOptions& options,
               Scene* scene) {
  const std::string path =
      (fs::path(scene_dir) / StrCat("transforms_", SplitName(split), ".json")).string();
  const BlenderTransforms transforms = ParseBlenderTransforms(ReadFileToString(path), path);
  const double camera_angle_x = transforms.camera_angle_x;
  const int skip = split == Split::kTrain ? 1 : options.test_skip;
  std::vector<View> views;
  for (size_t i = 0; i < transforms.frames.size(); i += skip) {
    const BlenderFrame& frame = transforms.frames[i];
    View view;
    view.image_path = (fs::path(scene_dir) / frame.file_path).lexically_normal().string();
    view.name = fs::path(frame.file_path).filename().string();
    view.world_from_cam = frame.world_from_cam;
    view.split = split;
    views.push_back(std::move(view));
  }
  if (options.load_images) {
    std::vector<std::string> paths;
    for (const View& view : views) paths.push_back(view.image_path);
    std::function<Image(Image)> halve;
    if (options.half_res) halve = [](Image image) { return HalveResolution(image); };
    std::vector<Image> images = ReadImages(paths, halve);
    for (size_t i = 0; i < views.size(); ++i) views[i].image = std::move(images[i]);
  }
  for (View& view : views) {
    ImageSize size;
    if (options.load_images) {
      size = {view.image.width, view.image.height, view.image.channels};
    } else {
      size = ReadImageSize(view.image_path);
      if (options.half_res) size = {size.width / 2, size.height / 2, size.channels};
    }
    if (!scene->views.empty()) {
      const PinholeCamera& first = scene->views.front().camera;
      CheckInput(size.width == first.width && size.height == first.height, view.image_path,
                 "image is ", size.width, "x", size.height, " but ", scene->views.front().image_path,
                 " is ", first.width, "x", first.height, " (all images must have one size)");
    }
    const double focal = 0.5 * size.width / std::tan(0.5 * camera_angle_x);
    view.camera = {size.width, size.height, focal, focal, 0.5 * size.width, 0.5 * size.height};
    view.near = options.near;
    view.far = options.far;
    scene->has_alpha = scene->has_alpha || size.channels == 4;
    scene->views.push_back(std::move(view));
  }
}

}  // namespace

void BlenderOptions::Check() const {
  if (test_skip < 1) throw InputError(StrCat("Blender test_skip must be >= 1, got ", test_skip));
  if (!(near > 0 && far > near)) {
    throw InputError(StrCat("Blender bounds must satisfy 0 < near < far, got ", near, ", ", far));
  }
}

Scene LoadBlenderScene(const std::string& scene_dir, const BlenderOptions& options) {
  options.Check();
  CheckInput(fs::is_directory(scene_dir), scene_dir, "scene folder not found");
  Scene scene;
  scene.source = scene_dir;
  scene.kind = SceneKind::kSynthetic;
  scene.near = options.near;
  scene.far = options.far;
  LoadSplit(scene_dir, Split::kTrain, options, &scene);
  for (Split split : {Split::kVal, Split::kTest}) {
    if (fs::exists(fs::path(scene_dir) / StrCat("transforms_", SplitName(split), ".json"))) {
      LoadSplit(scene_dir, split, options, &scene);
    }
  }
  return scene;
}

}  // namespace nerf
