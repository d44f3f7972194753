// `nerf poses`: a folder of photos in, a scene folder out that `nerf train` reads directly:
//   SCENE/images/ (the registered photos), images_2/4/8 (area-downscaled, as LLFF makes them),
//   SCENE/poses_bounds.npy (written last: a folder without it is not a scene), SCENE/transforms.json,
//   SCENE/colmap/ (database, sparse model, one log per stage, report.json).
// A rerun with the same photos and options reuses the COLMAP model.
#ifndef SFM_POSE_PIPELINE_H_
#define SFM_POSE_PIPELINE_H_

#include <string>
#include <vector>

#include "sfm/colmap_runner.h"

namespace nerf {

struct PosePipelineOptions {
  ColmapOptions colmap;
  // Fail when fewer than this fraction of the photos get a pose.
  double min_registered_fraction = 0.75;
  // Downscaled copies images_N for these N (skipped where the result would be under 64 px wide).
  std::vector<int> downscale_factors = {2, 4, 8};
  void Check() const;  // throws InputError
};

struct PosePipelineReport {
  std::vector<ColmapStageReport> stages;  // empty when the model was reused
  bool reused = false;
  size_t n_images = 0;
  size_t n_registered = 0;
  size_t n_points = 0;
  double mean_reprojection_error = 0;
  std::string matcher;
  std::vector<std::string> warnings;
};

PosePipelineReport RecoverPoses(const std::string& images_dir, const std::string& scene_dir,
                                const PosePipelineOptions& options);

}  // namespace nerf

#endif  // SFM_POSE_PIPELINE_H_
