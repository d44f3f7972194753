#include "sfm/pose_pipeline.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "datasets/image.h"
#include "datasets/llff_loader.h"
#include "sfm/colmap_model.h"
#include "sfm/isolated_cameras.h"
#include "sfm/llff_export.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

void PosePipelineOptions::Check() const {
  colmap.Check();
  matcher.Check();
  video.Check();
  if (!(min_registered_fraction > 0 && min_registered_fraction <= 1)) {
    throw InputError("min_registered_fraction must be in (0, 1]");
  }
  if (!(images.max_ignored_shift_px >= 0)) throw InputError("max_ignored_shift_px must be >= 0");
  // Below 1 at least half the cameras would count as isolated (half are at least the median spacing from
  // their nearest neighbour); 2 is the least that still means far.
  if (!(max_camera_isolation == 0 || max_camera_isolation >= 2)) {
    throw InputError("max_camera_isolation must be 0 (keep every photo) or at least 2");
  }
}

namespace {

void Warn(PosePipelineReport* report, const std::string& message) {
  std::fprintf(stderr, "warning: %s\n", message.c_str());
  report->warnings.push_back(message);
}

// The photos of a folder, sorted by name (the order COLMAP and poses_bounds.npy use).
std::vector<fs::path> ListPhotos(const std::string& images_dir, PosePipelineReport* report) {
  std::vector<fs::path> photos;
  for (const auto& entry : fs::directory_iterator(images_dir)) {
    if (!entry.is_regular_file()) continue;
    // macOS leaves "._NAME" files (its resource forks) beside copied photos, with the photo's
    // extension and no image in them; other hidden files are no photos either.
    if (entry.path().filename().string().rfind('.', 0) == 0) {
      Warn(report, StrCat("skipping ", entry.path().string(), " (a hidden file)"));
      continue;
    }
    if (HasImageExtension(entry.path().string())) {
      photos.push_back(entry.path());
    } else {
      Warn(report, StrCat("skipping ", entry.path().string(), " (not an image)"));
    }
  }
  std::sort(photos.begin(), photos.end());
  CheckInput(!photos.empty(), images_dir, "contains no images (.jpg, .jpeg, .png, .tif)");
  CheckInput(photos.size() >= 3, images_dir, "has ", photos.size(), " image(s); poses need at least 3 overlapping photos");
  return photos;
}

std::vector<fs::path> VideoFrames(const std::string& video, const fs::path& scene, const VideoFrameOptions& options,
                                  PosePipelineReport* report) {
  std::fprintf(stderr, "[poses] extracting about %d frames from %s\n", options.target_frames, video.c_str());
  const ExtractedFrames frames = ExtractVideoFrames(video, (scene / "video_frames").string(), options);
  std::fprintf(stderr, "[poses] kept %zu of %d frames (the sharpest of each window) in %.1f s\n", frames.paths.size(),
               frames.decoded_frames, frames.seconds);
  if (frames.dropped_duplicates > 0 || frames.dropped_blurred > 0) {
    Warn(report, StrCat(video, ": dropped ", frames.dropped_duplicates,
                        " frame(s) that repeated the one before (the camera stood still) and ", frames.dropped_blurred,
                        " blurred one(s); ", frames.paths.size(), " frames go to COLMAP"));
  }
  report->stages.push_back({"video_frames", frames.seconds});
  // Containers estimate their count for some formats; far fewer frames means the file was cut.
  if (frames.decoded_frames < 0.9 * frames.listed_frames) {
    Warn(report, StrCat(video, ": the video ends after ", frames.decoded_frames, " of the ", frames.listed_frames,
                        " frames its container lists (cut short or damaged?); going on with those"));
  }
  return std::vector<fs::path>(frames.paths.begin(), frames.paths.end());
}

// "3 photos are 8x8 (0.png, 1.png, ...)": a group's count, its label, its first photos.
std::string DescribeGroup(const std::vector<std::string>& names, const std::string& label) {
  return StrCat(names.size(), names.size() == 1 ? " photo is " : " photos are ", label, " (", names[0],
                names.size() > 1 ? ", " + names[1] : "", names.size() > 2 ? ", ..." : "", ")");
}

// All photos must have one size (one camera); returns it. Otherwise the refusal names each size's
// group, its count and its first photos, so that the user can keep one group.
ImageSize CheckPhotoSizes(const std::string& images_dir, const std::vector<fs::path>& photos) {
  std::map<std::pair<int, int>, std::vector<std::string>> groups;
  ImageSize first;
  for (size_t i = 0; i < photos.size(); ++i) {
    const ImageSize size = ReadImageSize(photos[i].string());  // throws naming an unreadable file
    if (i == 0) first = size;
    groups[{size.width, size.height}].push_back(photos[i].filename().string());
  }
  if (groups.size() == 1) return first;
  std::string listing;
  for (const auto& [size, names] : groups) {
    listing += StrCat(listing.empty() ? "" : "; ", DescribeGroup(names, StrCat(size.first, "x", size.second)));
  }
  throw InputError(StrCat(images_dir, ": mixed resolutions, from more than one camera or setting: ", listing,
                          ". Keep the photos of one size in the folder"));
}

// The photos come from one camera as far as their EXIF says: COLMAP is given one camera for all of
// them (one focal length, one distortion), which two camera models would not share. Photos that
// name no camera (EXIF stripped by an editor) join any group.
void CheckOneCameraModel(const std::string& images_dir, const std::vector<fs::path>& photos) {
  std::map<std::string, std::vector<std::string>> groups;
  for (const fs::path& photo : photos) {
    const std::unique_ptr<OIIO::ImageInput> input = OIIO::ImageInput::open(photo.string());
    if (!input) continue;  // CheckPhotoSizes already read it
    std::string make = input->spec().get_string_attribute("Make"), model = input->spec().get_string_attribute("Model");
    if (make.empty() && model.empty()) continue;
    if (!make.empty() && model.rfind(make, 0) != 0) model = make + " " + model;  // "Canon Canon EOS R5" once
    groups[model].push_back(photo.filename().string());
  }
  if (groups.size() <= 1) return;
  std::string listing;
  for (const auto& [camera, names] : groups) {
    listing += StrCat(listing.empty() ? "" : "; ", DescribeGroup(names, "from " + camera));
  }
  throw InputError(StrCat(images_dir, ": photos from more than one camera: ", listing,
                          ". COLMAP would fit one lens to all of them; keep the photos of one camera in the folder"));
}

// The photos as COLMAP reads them, in WORK/input_images: hard links, or upright copies of photos
// stored rotated (EXIF orientation), since COLMAP reads pixels as stored.
void StagePhotos(const std::vector<fs::path>& photos, const fs::path& target) {
  std::error_code error;
  fs::remove_all(target, error);
  fs::create_directories(target);
  for (const fs::path& photo : photos) {
    const fs::path destination = target / photo.filename();
    const ImageSize size = ReadImageSize(photo.string());
    if (size.orientation != 1) {
      ResizeImageFile(photo.string(), destination.string(), size.width, size.height);
      continue;
    }
    fs::create_hard_link(photo, destination, error);
    if (error) fs::copy_file(photo, destination, fs::copy_options::overwrite_existing);
  }
}

json Fingerprint(const std::vector<fs::path>& photos, const std::string& matcher, const PosePipelineOptions& options) {
  json f;
  for (const fs::path& photo : photos) {
    f["images"].push_back({photo.filename().string(), fs::file_size(photo),
                           static_cast<int64_t>(fs::last_write_time(photo).time_since_epoch().count())});
  }
  f["max_image_size"] = options.colmap.max_image_size;
  f["max_num_features"] = options.colmap.max_num_features;
  f["first_octave"] = options.colmap.first_octave;
  f["max_num_orientations"] = options.colmap.max_num_orientations;
  f["matcher"] = matcher;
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

// Why COLMAP's mapper made no model, in plain words, from what its log says.
std::string MapperFailureReason(const std::string& log_path) {
  std::string log;
  try {
    log = ReadFileToString(log_path);
  } catch (const InputError&) {
  }
  if (log.find("No good initial image pair found") != std::string::npos) {
    return "no pair of photos could start the reconstruction: the pairs that share enough features have too "
           "little baseline between them (photos that are identical or taken from one spot). Move between photos, "
           "walking around the subject";
  }
  if (log.find("Could not register") != std::string::npos || log.find("registered images: 0") != std::string::npos) {
    return "the photos could not be joined into one reconstruction; take more photos with more overlap";
  }
  return "the photos share too few features (try more photos with more overlap, or less motion blur)";
}

// COLMAP's model of the photos: the one of an identical earlier run, or a new one.
std::string RunOrReuseColmap(const std::vector<fs::path>& photos, const std::string& source, const fs::path& scene,
                             const PosePipelineOptions& options, PosePipelineReport* report) {
  const fs::path work = scene / "colmap";
  fs::create_directories(work);
  const json fingerprint = Fingerprint(photos, report->matcher.matcher, options);
  const fs::path fingerprint_path = work / "inputs.json";
  if (fs::exists(fingerprint_path) && json::parse(ReadFileToString(fingerprint_path.string())) == fingerprint) {
    const std::string model_dir = LargestModel(work / "sparse", report);
    report->reused = !model_dir.empty();
    if (report->reused) return model_dir;
  }
  fs::remove(scene / "poses_bounds.npy");
  fs::remove(fingerprint_path);
  StagePhotos(photos, work / "input_images");
  const ColmapOptions& c = options.colmap;
  std::fprintf(stderr, "[poses] %zu photos; SIFT at <= %d px from octave %d, %d features with %d orientation(s)\n",
               photos.size(), c.max_image_size, c.first_octave, c.max_num_features, c.max_num_orientations);
  try {
    for (const ColmapStageReport& stage :
         RunColmap((work / "input_images").string(), photos.size(), report->matcher.matcher, work.string(), c)) {
      report->stages.push_back(stage);
    }
  } catch (const ColmapStageError& error) {
    // The mapper exits non-zero when it builds no model: that case gets its reason below.
    if (error.stage != "mapper") throw;
  } catch (const ColmapInterrupted& stop) {
    // What COLMAP wrote is partial: removed, and the folder says why, until a run completes.
    std::error_code ignored;
    fs::remove(work / "database.db", ignored);
    fs::remove_all(work / "sparse", ignored);
    fs::remove(work / "vocab_tree.bin", ignored);
    WriteStringAtomically((work / "INTERRUPTED.txt").string(),
                          StrCat(stop.what(), "; its partial outputs were removed. The next run starts COLMAP over.\n"));
    throw Interrupted(StrCat(source, ": ", stop.what(), "; COLMAP was ended and its partial database removed (",
                             (work / "INTERRUPTED.txt").string(), "); running the command again starts it over"));
  }
  const std::string model_dir = LargestModel(work / "sparse", report);
  if (model_dir.empty()) {
    const std::string reason = MapperFailureReason((work / "mapper.log").string());
    // The folder says it holds no model; the next run starts afresh.
    fs::remove_all(work / "sparse");
    WriteStringAtomically((work / "FAILED.txt").string(), reason + "\n");
    throw InputError(StrCat(source, ": COLMAP registered no images: ", reason, " (details: ", (work / "mapper.log").string(), ")"));
  }
  fs::remove(work / "FAILED.txt");
  fs::remove(work / "INTERRUPTED.txt");
  WriteStringAtomically(fingerprint_path.string(), fingerprint.dump(2));
  return model_dir;
}

// The photos COLMAP registered (sorted); fails below min_registered_fraction, warns otherwise.
std::vector<fs::path> RegisteredPhotos(const ColmapModel& model, const std::vector<fs::path>& photos,
                                       const std::string& source, const PosePipelineOptions& options,
                                       PosePipelineReport* report) {
  std::set<std::string> registered;
  for (const auto& [id, image] : model.images) registered.insert(image.name);
  std::vector<fs::path> kept;
  std::string missing;
  for (const fs::path& photo : photos) {
    if (registered.count(photo.filename().string())) {
      kept.push_back(photo);
    } else {
      missing += " " + photo.filename().string();
    }
  }
  if (kept.size() < photos.size()) {
    const double fraction = static_cast<double>(kept.size()) / photos.size();
    CheckInput(fraction >= options.min_registered_fraction, source, "only ", kept.size(), " of ", photos.size(),
               " photos got a pose; not registered:", missing,
               ". Try: more overlap between photos, --matcher exhaustive, or a larger --sift-size.");
    Warn(report, StrCat(photos.size() - kept.size(), " photo(s) got no pose and are left out:", missing));
  }
  return kept;
}

// Takes the photos whose cameras are isolated (sfm/isolated_cameras.h) out of the model and out of
// `kept`, and says which.
void LeaveOutIsolatedCameras(double max_isolation, ColmapModel* model, std::vector<fs::path>* kept,
                             PosePipelineReport* report) {
  report->isolated = RemoveIsolatedImages(max_isolation, report->matcher.capture_order, model);
  const std::vector<RemovedImage>& removed = report->isolated;
  if (removed.empty()) return;
  std::set<std::string> names;
  std::string list;
  for (const RemovedImage& image : removed) {
    names.insert(image.name);
    list += StrCat(" ", image.name, " (", std::round(image.isolation * 10) / 10, "x)");
  }
  kept->erase(std::remove_if(kept->begin(), kept->end(),
                             [&](const fs::path& photo) { return names.count(photo.filename().string()) > 0; }),
              kept->end());
  Warn(report,
       StrCat(removed.size(), " photo(s) left out: COLMAP put their camera more than ", max_isolation,
              " times the typical spacing between neighbouring cameras from every other camera",
              report->matcher.capture_order ? ", or from both the photos before and after it in capture order" : "",
              " (a misregistration; --max-camera-isolation 0 keeps them):", list));
}

LensCamera SceneLens(const ColmapModel& model, const std::string& source) {
  CheckInput(model.cameras.size() == 1, source, "COLMAP's model has ", model.cameras.size(),
             " cameras; the pipeline shares one camera between all photos");
  const ColmapCamera& camera = model.cameras.begin()->second;
  return LensCameraFromColmap(camera.model, static_cast<int>(camera.width), static_cast<int>(camera.height),
                              camera.params);
}

std::string LensDescription(const ColmapModel& model) {
  const ColmapCamera& camera = model.cameras.begin()->second;
  std::string text = camera.model;
  for (double p : camera.params) text += StrCat(" ", p);
  return text;
}

void WriteReportJson(const fs::path& path, const PosePipelineReport& report, const PosePipelineOptions& options) {
  json summary;
  for (const ColmapStageReport& stage : report.stages) summary["stages"][stage.name] = stage.seconds;
  summary["reused"] = report.reused;
  summary["from_video"] = report.from_video;
  summary["images"] = report.n_images;
  summary["registered"] = report.n_registered;
  summary["points"] = report.n_points;
  summary["mean_reprojection_error_px"] = report.mean_reprojection_error;
  summary["matcher"] = report.matcher.matcher;
  summary["matcher_reason"] = report.matcher.reason;
  if (report.matcher.order_score >= 0) summary["order_score"] = report.matcher.order_score;
  summary["max_image_size"] = options.colmap.max_image_size;
  summary["max_num_features"] = options.colmap.max_num_features;
  summary["first_octave"] = options.colmap.first_octave;
  summary["max_num_orientations"] = options.colmap.max_num_orientations;
  summary["lens"] = report.lens_model;
  summary["undistorted"] = report.images.undistorted;
  summary["max_distortion_shift_px"] = report.images.max_shift_px;
  summary["undistortion_zoom"] = report.images.zoom;
  summary["training_images"] = report.images.training_factor == 1 ? "images" : StrCat("images_", report.images.training_factor);
  for (const RemovedImage& camera : report.isolated) {
    summary["isolated_left_out"].push_back(
        {{"name", camera.name}, {"isolation", camera.isolation}, {"capture_order_jump", camera.capture_order_jump}});
  }
  summary["max_camera_isolation"] = options.max_camera_isolation;
  summary["warnings"] = report.warnings;
  WriteStringAtomically(path.string(), summary.dump(2) + "\n");
}

}  // namespace

PosePipelineReport RecoverPoses(const std::string& input, const std::string& scene_dir,
                                const PosePipelineOptions& options) {
  options.Check();
  PosePipelineReport report;
  const fs::path scene(scene_dir);
  report.from_video = fs::is_regular_file(input) && HasVideoExtension(input);
  CheckInput(report.from_video || fs::is_directory(input), input,
             fs::exists(input) ? "is neither a folder of photos nor a video (.mp4 .mov .m4v .avi .mkv .webm)"
                               : "image folder not found (nor a video file of that name)");
  CheckInput(fs::absolute(input).lexically_normal() != fs::absolute(scene / "images").lexically_normal(), input,
             "is the output's own images folder; choose another output folder");
  const std::vector<fs::path> photos =
      report.from_video ? VideoFrames(input, scene, options.video, &report) : ListPhotos(input, &report);
  CheckPhotoSizes(input, photos);
  CheckOneCameraModel(input, photos);
  report.n_images = photos.size();

  std::vector<std::string> photo_paths(photos.begin(), photos.end());
  report.matcher = ChooseMatcher(photo_paths, report.from_video, options.matcher);
  std::fprintf(stderr, "[poses] matching: %s (%s)\n", report.matcher.matcher.c_str(), report.matcher.reason.c_str());
  const std::string model_dir = RunOrReuseColmap(photos, input, scene, options, &report);

  ColmapModel model = ReadColmapModel(model_dir);
  report.n_registered = model.images.size();
  report.n_points = model.points.size();
  report.mean_reprojection_error = model.MeanReprojectionError();
  std::vector<fs::path> kept = RegisteredPhotos(model, photos, input, options, &report);
  LeaveOutIsolatedCameras(options.max_camera_isolation, &model, &kept, &report);

  // Scene images from the photos as COLMAP saw them, then the poses in their camera.
  const LensCamera lens = SceneLens(model, input);
  report.lens_model = LensDescription(model);
  std::vector<std::string> staged;
  for (const fs::path& photo : kept) staged.push_back((scene / "colmap" / "input_images" / photo.filename()).string());
  std::fprintf(stderr, "[poses] writing the scene's images (%zu photos)\n", staged.size());
  report.images = WriteSceneImages(staged, lens, scene.string(), options.images);
  report.stages.push_back({"scene_images", report.images.seconds});
  const ExportedPoses poses = ExportLlffPoses(model, report.images.intrinsics);
  WriteStringAtomically((scene / "transforms.json").string(),
                        TransformsJson(report.images.intrinsics, poses, report.images.file_names));
  WriteReportJson(scene / "colmap" / "report.json", report, options);
  WriteLlffPosesBounds((scene / "poses_bounds.npy").string(), poses.poses_bounds);
  return report;
}

}  // namespace nerf
