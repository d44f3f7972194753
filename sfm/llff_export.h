// From a COLMAP model to the scene folder `nerf train` reads: LLFF's poses_bounds.npy (exactly as
// LLFF's imgs2poses writes it) and an instant-ngp / nerfstudio style transforms.json.
//
// poses_bounds rows follow sorted image names; each is [R | c | hwf] with rotation columns [down,
// right, backwards] (converted through datasets/camera_conventions.h), hwf of the input images, then
// near / far = the 0.1 and 99.9 percentiles of the depths of the points the camera sees.
#ifndef SFM_LLFF_EXPORT_H_
#define SFM_LLFF_EXPORT_H_

#include <string>
#include <vector>

#include "datasets/llff_loader.h"
#include "sfm/colmap_model.h"

namespace nerf {

// The pinhole camera of the scene's images (after undistortion, where the lens had distortion).
struct SceneIntrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::string model = "PINHOLE";  // the camera model the images follow
};

struct ExportedPoses {
  std::vector<std::string> names;  // sorted, registered images only
  LlffPosesBounds poses_bounds;
};

// hwf of every row is (height, width, fx) of `intrinsics` (LLFF has one focal and a centred
// principal point). Throws InputError when a registered image sees no 3D point (no bounds).
ExportedPoses ExportLlffPoses(const ColmapModel& model, const SceneIntrinsics& intrinsics);

// transforms.json: fl_x, fl_y, cx, cy, w, h, camera_angle_x, camera_model and per frame
// "images/NAME" (file_names: the scene's image files, in the order of poses.names; the prefix is
// `folder`) with the 4x4 camera-to-world in OpenGL axes.
std::string TransformsJson(const SceneIntrinsics& intrinsics, const ExportedPoses& poses,
                           const std::vector<std::string>& file_names, const std::string& folder = "images/");

}  // namespace nerf

#endif  // SFM_LLFF_EXPORT_H_
