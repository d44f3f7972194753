#include "sfm/scene_images.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <filesystem>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "datasets/llff_loader.h"
#include "sfm/undistortion.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

bool IsJpeg(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg";
}

void WriteMat(const std::string& path, const cv::Mat& image) {
  const std::vector<int> params = IsJpeg(path) ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 95}
                                               : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
  // Encoded in memory, then written as bytes: cv::imwrite does not report a write that fails
  // for a full disk, the byte writer does, naming the reason.
  std::vector<unsigned char> bytes;
  if (!cv::imencode(fs::path(path).extension().string(), image, bytes, params)) {
    throw InputError(StrCat(path, ": cannot encode image"));
  }
  WriteStringAtomically(path, std::string(bytes.begin(), bytes.end()));
}

void RecreateFolder(const fs::path& folder) {
  fs::remove_all(folder);
  fs::create_directories(folder);
}

// The pinhole camera the scene's images are written for: the undistorted one, or the lens's own
// (focal: the geometric mean, principal point centred) when its distortion is small enough to ignore.
UndistortedPinhole TrainingPinhole(const LensCamera& lens, bool undistort) {
  if (undistort) return MakeUndistortedPinhole(lens);
  UndistortedPinhole pinhole;
  pinhole.width = lens.width;
  pinhole.height = lens.height;
  pinhole.focal = std::sqrt(lens.fx * lens.fy);
  pinhole.cx = 0.5 * lens.width;
  pinhole.cy = 0.5 * lens.height;
  return pinhole;
}

// The new image set is written beside the old one, in hidden staging folders, and replaces it only
// once complete: a failure on the way (a full disk) leaves the scene's images as they were.
fs::path Staging(const fs::path& scene, const std::string& folder) { return scene / ("." + folder + ".partial"); }

std::string DownscaledFolder(int factor) { return StrCat("images_", factor); }

void PrepareStagingFolders(const fs::path& scene, int factor) {
  RecreateFolder(Staging(scene, "images"));
  if (factor > 1) RecreateFolder(Staging(scene, DownscaledFolder(factor)));
}

void RemoveStagingFolders(const fs::path& scene, int factor) {
  std::error_code ignored;
  fs::remove_all(Staging(scene, "images"), ignored);
  fs::remove_all(Staging(scene, DownscaledFolder(factor)), ignored);
}

// images/ and every images_N replaced by the staged set.
void InstallStagedFolders(const fs::path& scene, int factor) {
  fs::remove_all(scene / "images");
  for (const auto& entry : fs::directory_iterator(scene)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("images_", 0) == 0) fs::remove_all(entry.path());
  }
  fs::rename(Staging(scene, "images"), scene / "images");
  if (factor > 1) fs::rename(Staging(scene, DownscaledFolder(factor)), scene / DownscaledFolder(factor));
}

// Runs job(i) for i in [0, n) on every core; the first error, if any, is thrown after all ended.
void ForEachInParallel(size_t n, const std::function<void(size_t)>& job) {
  std::vector<std::string> errors(n);
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i = next++; i < n; i = next++) {
      try {
        job(i);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    }
  };
  std::vector<std::thread> threads;
  const unsigned n_threads = std::max(1u, std::thread::hardware_concurrency());
  // OpenCV's own threads would compete with ours.
  const int cv_threads = cv::getNumThreads();
  cv::setNumThreads(1);
  for (unsigned t = 1; t < n_threads; ++t) threads.emplace_back(work);
  work();
  for (std::thread& thread : threads) thread.join();
  cv::setNumThreads(cv_threads);
  for (const std::string& error : errors) {
    if (!error.empty()) throw InputError(error);
  }
}

// The photos into the staging folders: images/ (undistorted, or the photos themselves) and the
// images_N for training.
void WriteImageSet(const std::vector<std::string>& photos, const LensCamera& lens, const cv::Mat& map_x,
                   const cv::Mat& map_y, const fs::path& scene, const SceneImagesReport& report) {
  const int factor = report.training_factor;
  const cv::Size small_size(report.intrinsics.width / factor, report.intrinsics.height / factor);
  ForEachInParallel(photos.size(), [&](size_t i) {
    const fs::path target = Staging(scene, "images") / report.file_names[i];
    if (!report.undistorted) {
      std::error_code error;
      fs::create_hard_link(photos[i], target, error);
      if (error) fs::copy_file(photos[i], target, fs::copy_options::overwrite_existing);
      if (factor == 1) return;
    }
    // The photos as COLMAP saw them (they were staged upright, without an orientation tag).
    cv::Mat image = cv::imread(photos[i], cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    CheckInput(!image.empty(), photos[i], "cannot read image");
    CheckInput(image.cols == lens.width && image.rows == lens.height, photos[i], "is ", image.cols, "x", image.rows,
               " but COLMAP's camera is ", lens.width, "x", lens.height);
    if (report.undistorted) {
      image = UndistortPhoto(image, map_x, map_y);
      WriteMat(target.string(), image);
    }
    if (factor > 1) {
      cv::Mat small;
      cv::resize(image, small, small_size, 0, 0, cv::INTER_AREA);
      WriteMat((Staging(scene, DownscaledFolder(factor)) / (fs::path(photos[i]).stem().string() + ".png")).string(),
               small);
    }
  });
}

}  // namespace

SceneImagesReport WriteSceneImages(const std::vector<std::string>& photos, const LensCamera& lens,
                                   const std::string& scene_dir, const SceneImagesOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  SceneImagesReport report;
  report.max_shift_px = lens.IsPinhole() ? 0.0 : MaxDistortionShift(lens);
  report.undistorted = report.max_shift_px > options.max_ignored_shift_px;
  const UndistortedPinhole pinhole = TrainingPinhole(lens, report.undistorted);
  report.zoom = pinhole.zoom;
  report.intrinsics = {pinhole.width, pinhole.height, pinhole.focal, pinhole.focal, pinhole.cx, pinhole.cy, "PINHOLE"};
  report.training_factor = TrainingDownscaleFactor(pinhole.width, pinhole.height);
  const int factor = report.training_factor;
  const fs::path scene(scene_dir);
  PrepareStagingFolders(scene, factor);
  for (const std::string& photo : photos) {
    const fs::path path(photo);
    // Undistorted copies that are the training set are lossless.
    const bool keep_name = !report.undistorted || (factor > 1 && IsJpeg(path));
    report.file_names.push_back(keep_name ? path.filename().string() : path.stem().string() + ".png");
  }

  cv::Mat map_x, map_y;
  if (report.undistorted) UndistortionMaps(lens, pinhole, &map_x, &map_y);
  try {
    WriteImageSet(photos, lens, map_x, map_y, scene, report);
  } catch (const InputError& error) {
    RemoveStagingFolders(scene, factor);
    throw InputError(StrCat(error.what(), "; the scene's images in ", (scene / "images").string(),
                            " and its images_N are kept as they were"));
  } catch (...) {
    RemoveStagingFolders(scene, factor);
    throw;
  }
  InstallStagedFolders(scene, factor);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace nerf
