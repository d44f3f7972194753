#include "sfm/pose_pipeline.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "datasets/image.h"
#include "datasets/llff_loader.h"
#include "sfm/colmap_model.h"
#include "sfm/llff_export.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

void PosePipelineOptions::Check() const {
  colmap.Check();
  if (!(min_registered_fraction > 0 && min_registered_fraction <= 1)) {
    throw InputError("min_registered_fraction must be in (0, 1]");
  }
  for (int f : downscale_factors) {
    if (f < 2) throw InputError("downscale factors must be >= 2");
  }
}

namespace {

void Warn(PosePipelineReport* report, const std::string& message) {
  std::fprintf(stderr, "warning: %s\n", message.c_str());
  report->warnings.push_back(message);
}

// Copies (hard-links where possible) the photos into SCENE/images.
void StageImages(const std::vector<fs::path>& photos, const fs::path& target) {
  std::error_code error;
  if (fs::exists(target)) {
    for (const auto& entry : fs::directory_iterator(target)) fs::remove(entry.path(), error);
  }
  fs::create_directories(target);
  for (const fs::path& photo : photos) {
    const fs::path destination = target / photo.filename();
    fs::create_hard_link(photo, destination, error);
    if (error) fs::copy_file(photo, destination, fs::copy_options::overwrite_existing);
  }
}

json Fingerprint(const std::vector<fs::path>& photos, const PosePipelineOptions& options) {
  json f;
  for (const fs::path& photo : photos) {
    f["images"].push_back({photo.filename().string(), fs::file_size(photo),
                           static_cast<int64_t>(fs::last_write_time(photo).time_since_epoch().count())});
  }
  f["max_image_size"] = options.colmap.max_image_size;
  f["max_num_features"] = options.colmap.max_num_features;
  f["first_octave"] = options.colmap.first_octave;
  f["max_num_orientations"] = options.colmap.max_num_orientations;
  f["matcher"] = options.colmap.ChosenMatcher(photos.size());
  f["camera_model"] = options.colmap.camera_model;
  return f;
}

// The sub-model with the most registered images.
std::string LargestModel(const fs::path& sparse, PosePipelineReport* report) {
  std::string best;
  size_t best_count = 0, n_models = 0;
  if (!fs::is_directory(sparse)) return best;
  for (const auto& entry : fs::directory_iterator(sparse)) {
    if (!entry.is_directory()) continue;
    ++n_models;
    const size_t count = ReadColmapModel(entry.path().string()).images.size();
    if (count > best_count) {
      best_count = count;
      best = entry.path().string();
    }
  }
  if (n_models > 1) {
    Warn(report, StrCat("COLMAP found ", n_models, " disconnected models; keeping the largest (", best_count,
                        " images). The photos may not overlap enough."));
  }
  return best;
}

}  // namespace

PosePipelineReport RecoverPoses(const std::string& images_dir, const std::string& scene_dir,
                                const PosePipelineOptions& options) {
  options.Check();
  PosePipelineReport report;
  CheckInput(fs::is_directory(images_dir), images_dir, "image folder not found");
  std::vector<fs::path> photos;
  for (const auto& entry : fs::directory_iterator(images_dir)) {
    if (!entry.is_regular_file()) continue;
    if (HasImageExtension(entry.path().string())) {
      photos.push_back(entry.path());
    } else {
      Warn(&report, StrCat("skipping ", entry.path().string(), " (not an image)"));
    }
  }
  std::sort(photos.begin(), photos.end());
  CheckInput(!photos.empty(), images_dir, "contains no images (.jpg, .jpeg, .png, .tif)");
  CheckInput(photos.size() >= 3, images_dir, "has ", photos.size(), " image(s); poses need at least 3 overlapping photos");
  ImageSize first;
  for (size_t i = 0; i < photos.size(); ++i) {
    const ImageSize size = ReadImageSize(photos[i].string());  // throws naming an unreadable file
    if (i == 0) first = size;
    CheckInput(size.width == first.width && size.height == first.height, photos[i].string(), "is ", size.width,
               "x", size.height, " but ", photos[0].string(), " is ", first.width, "x", first.height,
               " (mixed resolutions: use photos from one camera setting)");
  }
  report.n_images = photos.size();
  report.matcher = options.colmap.ChosenMatcher(photos.size());

  const fs::path scene(scene_dir);
  const fs::path work = scene / "colmap";
  fs::create_directories(work);
  CheckInput(fs::absolute(images_dir) != fs::absolute(scene / "images"), images_dir,
             "is the output's own images folder; choose another output folder");
  const json fingerprint = Fingerprint(photos, options);
  const fs::path fingerprint_path = work / "inputs.json";
  std::string model_dir;
  if (fs::exists(fingerprint_path) && json::parse(ReadFileToString(fingerprint_path.string())) == fingerprint) {
    model_dir = LargestModel(work / "sparse", &report);
    report.reused = !model_dir.empty();
  }
  if (!report.reused) {
    fs::remove(scene / "poses_bounds.npy");
    fs::remove(fingerprint_path);
    StageImages(photos, work / "input_images");
    std::fprintf(stderr,
                 "[poses] %zu photos %dx%d; SIFT at <= %d px from octave %d, %d features with %d orientation(s), "
                 "%s matching\n",
                 photos.size(), first.width, first.height, options.colmap.max_image_size, options.colmap.first_octave,
                 options.colmap.max_num_features, options.colmap.max_num_orientations, report.matcher.c_str());
    report.stages = RunColmap((work / "input_images").string(), photos.size(), work.string(), options.colmap);
    model_dir = LargestModel(work / "sparse", &report);
    CheckInput(!model_dir.empty(), images_dir, "COLMAP registered no images: the photos share too few features. ",
               "Try more photos with more overlap, or less motion blur.");
    WriteStringAtomically(fingerprint_path.string(), fingerprint.dump(2));
  }

  const ColmapModel model = ReadColmapModel(model_dir);
  report.n_registered = model.images.size();
  report.n_points = model.points.size();
  report.mean_reprojection_error = model.MeanReprojectionError();
  std::set<std::string> registered;
  for (const auto& [id, image] : model.images) registered.insert(image.name);
  std::vector<std::string> missing;
  for (const fs::path& photo : photos) {
    if (!registered.count(photo.filename().string())) missing.push_back(photo.filename().string());
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& name : missing) list += " " + name;
    const double fraction = static_cast<double>(report.n_registered) / photos.size();
    CheckInput(fraction >= options.min_registered_fraction, images_dir, "only ", report.n_registered, " of ",
               photos.size(), " photos got a pose; not registered:", list,
               ". Try: more overlap between photos, --matcher exhaustive, or a larger --sift-size.");
    Warn(&report, StrCat(missing.size(), " photo(s) got no pose and are left out:", list));
  }

  // The scene folder: registered photos, downscaled sets, transforms.json, then poses_bounds.npy.
  std::vector<fs::path> kept;
  for (const fs::path& photo : photos) {
    if (registered.count(photo.filename().string())) kept.push_back(photo);
  }
  StageImages(kept, scene / "images");
  std::vector<int> factors;
  for (int factor : options.downscale_factors) {
    const fs::path folder = scene / StrCat("images_", factor);
    fs::remove_all(folder);
    if (first.width / factor < 64) continue;
    fs::create_directories(folder);
    factors.push_back(factor);
  }
  std::fprintf(stderr, "[poses] writing downscaled images (%zu photos x %zu sizes)\n", kept.size(), factors.size());
  // Each photo is decoded once for all its sizes; photos in parallel.
  std::vector<std::string> errors(kept.size());
#pragma omp parallel for schedule(dynamic)
  for (size_t k = 0; k < kept.size(); ++k) {
    std::vector<ResizeTarget> targets;
    for (int factor : factors) {
      targets.push_back({(scene / StrCat("images_", factor) / (kept[k].stem().string() + ".png")).string(),
                         first.width / factor, first.height / factor});
    }
    try {
      ResizeImageFileTo(kept[k].string(), targets);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  }
  for (const std::string& error : errors) {
    if (!error.empty()) throw InputError(error);
  }
  const ExportedPoses poses = ExportLlffPoses(model);
  WriteStringAtomically((scene / "transforms.json").string(), TransformsJson(model, poses));
  json summary;
  for (const ColmapStageReport& stage : report.stages) summary["stages"][stage.name] = stage.seconds;
  summary["reused"] = report.reused;
  summary["images"] = report.n_images;
  summary["registered"] = report.n_registered;
  summary["points"] = report.n_points;
  summary["mean_reprojection_error_px"] = report.mean_reprojection_error;
  summary["matcher"] = report.matcher;
  summary["max_image_size"] = options.colmap.max_image_size;
  summary["max_num_features"] = options.colmap.max_num_features;
  summary["first_octave"] = options.colmap.first_octave;
  summary["max_num_orientations"] = options.colmap.max_num_orientations;
  summary["warnings"] = report.warnings;
  WriteStringAtomically((work / "report.json").string(), summary.dump(2) + "\n");
  WriteLlffPosesBounds((scene / "poses_bounds.npy").string(), poses.poses_bounds);
  return report;
}

}  // namespace nerf
