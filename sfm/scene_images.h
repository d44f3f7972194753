// The images of a scene folder, written from the registered photos: SCENE/images/ at the photos'
// size and, where the photos are larger than NeRF trains at, SCENE/images_N/ at the training size
// (datasets/llff_loader.h: TrainingDownscaleFactor). Only what training needs is written: without
// lens distortion images/ holds hard links to the photos; with it, undistorted copies (JPEG for
// JPEG photos when images/ is not the training set, else PNG). images_N is area-downscaled PNG
// (lossless, fast compression). Photos are processed in parallel.
#ifndef SFM_SCENE_IMAGES_H_
#define SFM_SCENE_IMAGES_H_

#include <string>
#include <vector>

#include "sfm/lens_distortion.h"
#include "sfm/llff_export.h"

namespace nerf {

struct SceneImagesOptions {
  // Lenses that move no pixel further than this (full resolution) are taken as pinhole: resampling
  // would blur more than the distortion misplaces.
  double max_ignored_shift_px = 0.5;
};

struct SceneImagesReport {
  SceneIntrinsics intrinsics;       // of SCENE/images
  bool undistorted = false;
  double max_shift_px = 0;          // the lens model's largest displacement from the pinhole
  double zoom = 1;                  // undistorted focal / lens focal
  int training_factor = 1;          // the images_N written (1: images/ is the training set)
  std::vector<std::string> file_names;  // in SCENE/images, one per photo, in the photos' order
  double seconds = 0;
};

// Writes SCENE/images (and images_N) for `photos`, all taken with `lens`. The set replaces the one
// there only once it is complete; on a failure (a full disk) the old set is kept as it was.
SceneImagesReport WriteSceneImages(const std::vector<std::string>& photos, const LensCamera& lens,
                                   const std::string& scene_dir, const SceneImagesOptions& options);

}  // namespace nerf

#endif  // SFM_SCENE_IMAGES_H_
