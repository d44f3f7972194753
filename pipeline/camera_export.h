// The cameras a training run refined, written in the layouts the poses step writes
// (OUT/cameras/poses_bounds.npy and OUT/cameras/transforms.json), in the input's world frame.
#ifndef PIPELINE_CAMERA_EXPORT_H_
#define PIPELINE_CAMERA_EXPORT_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/camera_set_comparison.h"
#include "nerf/models/model.h"
#include "pipeline/session.h"

namespace nerf {

// The inverse of the scene setup's normalisation: a pose of the prepared (normalised) scene in
// the loaded scene's world frame.
Eigen::Matrix4d WorldPoseFromNormalised(const PreparedScene& scene, const Eigen::Matrix4d& normalised_from_cam);
// The normalisation itself: a pose in the loaded scene's world frame in the prepared scene's frame.
Eigen::Matrix4d NormalisedPoseFromWorld(const PreparedScene& scene, const Eigen::Matrix4d& world_from_cam);

// Writes every view's camera (`poses` in the prepared scene's frame, in its view order; the focal
// length scaled by `focal_scale`) to folder/poses_bounds.npy and folder/transforms.json, in the
// input's world frame; frame paths are the images' absolute paths.
void WriteCameras(const std::string& folder, const LoadedScene& loaded, const std::vector<Eigen::Matrix4d>& poses,
                  double focal_scale);

// What WriteRefinedCameras wrote.
struct RefinedCamerasReport {
  std::string folder;  // OUT/cameras, or "" when the model did not refine its cameras
  double focal_scale = 1;
  // How far refinement moved the training views' cameras from the input poses, in figures no
  // choice of frame changes (pairwise relative rotation, centres after a similarity alignment);
  // cameras == 0 where fewer than two views were refined.
  CameraSetDifference moved_from_input;
};

// Writes OUT/cameras/ when the model refined its cameras: poses_bounds.npy and transforms.json with
// every view (the held-out ones as given), in the scene's view order, with the learned focal scale
// (frame paths are the images' absolute paths), and refinement.json with the focal scale and
// moved_from_input.
RefinedCamerasReport WriteRefinedCameras(const std::string& out_dir, const LoadedScene& loaded,
                                         const TrainableModel& model);
// Training output's line for it: "Refined cameras: FOLDER (...); moved from the input poses: ...".
std::string DescribeRefinedCameras(const RefinedCamerasReport& report);

}  // namespace nerf

#endif  // PIPELINE_CAMERA_EXPORT_H_
