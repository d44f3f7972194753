#include "datasets/llff_loader.h"

#include <algorithm>
#include <filesystem>
#include <limits>

#include "datasets/npy.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

LlffPosesBounds ReadLlffPosesBounds(const std::string& path) { return PosesBoundsFromNpy(ReadNpy(path), path); }

LlffPosesBounds PosesBoundsFromNpy(const NpyArray& array, const std::string& path) {
  CheckInput(array.shape.size() == 2 && array.shape[1] == 17, path,
             "expected an N x 17 array (LLFF poses_bounds), got shape with ", array.shape.size(),
             " dimensions", array.shape.size() == 2 ? StrCat(" and ", array.shape[1], " columns") : "");
  CheckInput(array.shape[0] > 0, path, "contains no poses");
  LlffPosesBounds result;
  for (size_t i = 0; i < array.shape[0]; ++i) {
    Matrix35d pose;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 5; ++c) pose(r, c) = array.at(i, r * 5 + c);
    }
    CheckInput(pose.allFinite(), path, "row ", i, " has non-finite values");
    result.poses.push_back(pose);
    result.bounds.emplace_back(array.at(i, 15), array.at(i, 16));
  }
  return result;
}

void WriteLlffPosesBounds(const std::string& path, const LlffPosesBounds& poses_bounds) {
  NpyArray array;
  array.dtype = NpyDtype::kFloat64;
  array.shape = {poses_bounds.poses.size(), 17};
  for (size_t i = 0; i < poses_bounds.poses.size(); ++i) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 5; ++c) array.data.push_back(poses_bounds.poses[i](r, c));
    }
    array.data.push_back(poses_bounds.bounds[i](0));
    array.data.push_back(poses_bounds.bounds[i](1));
  }
  WriteNpy(path, array);
}

void LlffOptions::Check() const {
  if (downsample < 1) throw InputError(StrCat("LLFF downsample must be >= 1, got ", downsample));
  if (holdout < 0) throw InputError(StrCat("LLFF holdout must be >= 0, got ", holdout));
}

std::vector<std::string> ListImageFiles(const std::string& folder) {
  CheckInput(fs::is_directory(folder), folder, "image folder not found");
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.is_regular_file() && HasImageExtension(entry.path().string())) {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

int TrainingDownscaleFactor(int width, int height) {
  int factor = 1;
  while (static_cast<double>(width / factor) * (height / factor) > kMaxTrainingPixels && width / factor > 1) {
    factor *= 2;
  }
  return factor;
}

int DefaultLlffDownsample(const std::string& scene_dir) {
  int best = 0, smallest = 0;
  double best_pixels = 0, smallest_pixels = std::numeric_limits<double>::infinity();
  for (const auto& entry : fs::directory_iterator(scene_dir)) {
    if (!entry.is_directory()) continue;
    const std::string name = entry.path().filename().string();
    int factor = 0;
    if (name == "images") {
      factor = 1;
    } else if (name.rfind("images_", 0) == 0 && name.size() > 7 &&
               name.find_first_not_of("0123456789", 7) == std::string::npos) {
      factor = std::stoi(name.substr(7));
    }
    if (factor < 1) continue;
    const std::vector<std::string> files = ListImageFiles(entry.path().string());
    if (files.empty()) continue;
    const ImageSize size = ReadImageSize(files.front());
    const double pixels = static_cast<double>(size.width) * size.height;
    if (pixels <= kMaxTrainingPixels && pixels > best_pixels) best = factor, best_pixels = pixels;
    if (pixels < smallest_pixels) smallest = factor, smallest_pixels = pixels;
  }
  CheckInput(smallest > 0, scene_dir, "has no image folder (images/ or images_N/) with images");
  return best > 0 ? best : smallest;
}

void SetLlffCamera(const LlffPosesBounds& poses_bounds, size_t i, const ImageSize& size, const std::string& path,
                   View* view) {
  const Matrix35d& llff = poses_bounds.poses[i];
  const double hwf_height = llff(0, 4), hwf_width = llff(1, 4), focal = llff(2, 4);
  CheckInput(hwf_height > 0 && hwf_width > 0 && focal > 0, path, "row ", i,
             " has a non-positive height, width or focal");
  view->camera.width = size.width;
  view->camera.height = size.height;
  view->camera.fx = focal * size.width / hwf_width;
  view->camera.fy = focal * size.height / hwf_height;
  view->camera.cx = 0.5 * size.width;
  view->camera.cy = 0.5 * size.height;
  view->world_from_cam = WorldFromCamFromLlff(llff);
  CheckRotation(view->world_from_cam, StrCat(path, " row ", i));
  view->near = poses_bounds.bounds[i](0);
  view->far = poses_bounds.bounds[i](1);
  CheckInput(view->near > 0 && view->far > view->near, path, "row ", i, " has invalid bounds near=", view->near,
             " far=", view->far);
}

Scene LoadLlffScene(const std::string& scene_dir, const LlffOptions& options) {
  options.Check();
  CheckInput(fs::is_directory(scene_dir), scene_dir, "scene folder not found");
  const std::string poses_path = (fs::path(scene_dir) / "poses_bounds.npy").string();
  const LlffPosesBounds poses_bounds = ReadLlffPosesBounds(poses_path);

  const std::string folder_name =
      options.downsample == 1 ? "images" : StrCat("images_", options.downsample);
  const std::string image_dir = (fs::path(scene_dir) / folder_name).string();
  const std::vector<std::string> files = ListImageFiles(image_dir);
  CheckInput(!files.empty(), image_dir, "contains no images");
  CheckInput(files.size() == poses_bounds.poses.size(), image_dir, "has ", files.size(),
             " images but ", poses_path, " has ", poses_bounds.poses.size(), " poses");

  Scene scene;
  scene.source = scene_dir;
  scene.near = std::numeric_limits<double>::infinity();
  scene.far = 0.0;
  std::vector<Eigen::Matrix4d> poses;
  ImageSize first_size;
  std::vector<Image> images;
  if (options.load_images) images = ReadImages(files);
  for (size_t i = 0; i < files.size(); ++i) {
    View view;
    view.image_path = files[i];
    view.name = fs::path(files[i]).filename().string();
    ImageSize size;
    if (options.load_images) {
      view.image = std::move(images[i]);
      size = {view.image.width, view.image.height, view.image.channels};
    } else {
      size = ReadImageSize(files[i]);
    }
    if (i == 0) first_size = size;
    CheckInput(size.width == first_size.width && size.height == first_size.height, files[i],
               "image is ", size.width, "x", size.height, " but ", files[0], " is ",
               first_size.width, "x", first_size.height, " (all images must have one size)");

    SetLlffCamera(poses_bounds, i, size, poses_path, &view);
    view.split = (options.holdout > 0 && i % options.holdout == 0) ? Split::kTest : Split::kTrain;
    scene.near = std::min(scene.near, view.near);
    scene.far = std::max(scene.far, view.far);
    poses.push_back(view.world_from_cam);
    scene.views.push_back(std::move(view));
  }
  scene.has_alpha = false;
  scene.kind = ClassifyCameraLayout(poses);
  return scene;
}

}  // namespace nerf
