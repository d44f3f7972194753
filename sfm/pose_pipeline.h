// `nerf poses`: a folder of photos or a video in, a scene folder out that `nerf train` reads:
//   SCENE/images/ (the registered photos, undistorted to a pinhole camera where the lens had
//   distortion) and SCENE/images_N/ at the training size where the photos are larger
//   (sfm/scene_images.h), SCENE/poses_bounds.npy (written last: a folder without it is not a
//   scene), SCENE/transforms.json, SCENE/colmap/ (database, sparse model, one log per stage,
//   report.json), SCENE/video_frames/ for a video.
// Stages: (video frames) -> matcher choice -> COLMAP features, (vocabulary tree), matching, mapping
// -> registered photos -> scene images -> poses. A rerun with the same photos and options reuses
// the COLMAP model.
#ifndef SFM_POSE_PIPELINE_H_
#define SFM_POSE_PIPELINE_H_

#include <string>
#include <vector>

#include "sfm/colmap_runner.h"
#include "sfm/isolated_cameras.h"
#include "sfm/matcher_choice.h"
#include "sfm/scene_images.h"
#include "sfm/video_frames.h"

namespace nerf {

struct PosePipelineOptions {
  ColmapOptions colmap;
  MatcherChoiceOptions matcher;
  VideoFrameOptions video;
  SceneImagesOptions images;
  // Fail when fewer than this fraction of the photos get a pose.
  double min_registered_fraction = 0.75;
  // Leave out a photo whose camera is more than this many times the capture's typical spacing from
  // every other camera: COLMAP misregistered it (sfm/isolated_cameras.h). 0 keeps every photo.
  double max_camera_isolation = 5;
  void Check() const;  // throws InputError
};

struct PosePipelineReport {
  std::vector<ColmapStageReport> stages;  // seconds per stage (COLMAP's empty when the model was reused)
  bool reused = false;
  bool from_video = false;
  size_t n_images = 0;
  size_t n_registered = 0;
  size_t n_points = 0;
  double mean_reprojection_error = 0;
  MatcherChoice matcher;
  SceneImagesReport images;
  std::string lens_model;  // COLMAP's camera model and parameters, for the report
  std::vector<RemovedImage> isolated;  // registered but left out (max_camera_isolation)
  std::vector<std::string> warnings;
};

// `input`: a folder of photos or a video file.
PosePipelineReport RecoverPoses(const std::string& input, const std::string& scene_dir,
                                const PosePipelineOptions& options);

}  // namespace nerf

#endif  // SFM_POSE_PIPELINE_H_
