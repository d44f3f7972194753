#include <cstdio>
#include <filesystem>

#include "pipeline/commands.h"
#include "pipeline/session.h"
#include "sfm/pose_pipeline.h"

namespace nerf {
namespace fs = std::filesystem;

int RunPoses(const PosesArgs& args) {
  EnsureWritableFolder(args.scene_dir);
  PosePipelineOptions options;
  options.colmap.max_image_size = args.sift_size;
  options.colmap.max_num_features = args.max_features;
  options.colmap.matcher = args.matcher;
  const PosePipelineReport report = RecoverPoses(args.images_dir, args.scene_dir, options);
  double total = 0;
  for (const ColmapStageReport& stage : report.stages) {
    std::printf("  %-22s %7.1f s\n", stage.name.c_str(), stage.seconds);
    total += stage.seconds;
  }
  std::printf("Poses: %zu of %zu photos registered, %zu points, mean reprojection error %.3f px%s%s\n",
              report.n_registered, report.n_images, report.n_points, report.mean_reprojection_error,
              report.reused ? " (COLMAP model reused)" : "",
              report.reused ? "" : (", COLMAP " + std::to_string(static_cast<int>(total + 0.5)) + " s").c_str());
  std::printf("Scene: %s\n", (fs::path(args.scene_dir) / "poses_bounds.npy").string().c_str());
  return 0;
}

}  // namespace nerf
