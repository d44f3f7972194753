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
  options.matcher.requested = args.matcher;
  options.max_camera_isolation = args.max_camera_isolation;
  const PosePipelineReport report = RecoverPoses(args.images_dir, args.scene_dir, options);
  double colmap_seconds = 0;
  for (const ColmapStageReport& stage : report.stages) {
    std::printf("  %-22s %7.1f s\n", stage.name.c_str(), stage.seconds);
    if (stage.name != "video_frames" && stage.name != "scene_images") colmap_seconds += stage.seconds;
  }
  std::printf("Matching: %s (%s)\n", report.matcher.matcher.c_str(), report.matcher.reason.c_str());
  std::printf("Poses: %zu of %zu photos registered, %zu points, mean reprojection error %.3f px%s%s\n",
              report.n_registered, report.n_images, report.n_points, report.mean_reprojection_error,
              report.reused ? " (COLMAP model reused)" : "",
              report.reused ? "" : (", COLMAP " + std::to_string(static_cast<int>(colmap_seconds + 0.5)) + " s").c_str());
  for (const RemovedImage& camera : report.isolated) {
    std::printf("Left out: %s, its camera %.1fx the typical spacing from %s (misregistered by COLMAP)\n",
                camera.name.c_str(), camera.isolation,
                camera.capture_order_jump ? "both the photos before and after it" : "any other");
  }
  const SceneImagesReport& images = report.images;
  if (images.undistorted) {
    std::printf("Lens: %s; undistorted to a pinhole camera (distortion moved pixels up to %.1f px; focal %.1f px, "
                "zoom %.4f)\n",
                report.lens_model.c_str(), images.max_shift_px, images.intrinsics.fx, images.zoom);
  } else {
    std::printf("Lens: %s; used as a pinhole camera (distortion moves no pixel more than %.2f px)\n",
                report.lens_model.c_str(), images.max_shift_px);
  }
  std::printf("Training images: %s (%dx%d)\n",
              images.training_factor == 1 ? "images" : ("images_" + std::to_string(images.training_factor)).c_str(),
              images.intrinsics.width / images.training_factor, images.intrinsics.height / images.training_factor);
  std::printf("Scene: %s\n", (fs::path(args.scene_dir) / "poses_bounds.npy").string().c_str());
  return 0;
}

}  // namespace nerf
