// Blender synthetic scenes (the NeRF paper's format): transforms_{train,val,test}.json + RGBA PNGs.
//
// Each JSON has `camera_angle_x` (horizontal field of view, radians) and `frames`, each with
// `file_path` (relative to the scene folder, without ".png") and a 4x4 camera-to-world
// `transform_matrix` in OpenGL axes. Focal = 0.5 * W / tan(0.5 * camera_angle_x).
#ifndef DATASETS_BLENDER_LOADER_H_
#define DATASETS_BLENDER_LOADER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/scene.h"

namespace nerf {

struct BlenderOptions {
  // Halve the resolution (area average), as nerf-pytorch's --half_res.
  bool half_res = false;
  // Keep every `test_skip`-th frame of the val and test splits (nerf-pytorch's --testskip).
  int test_skip = 1;
  // false: read image sizes only, leave View::image empty.
  bool load_images = true;
  // Depth bounds of the Blender scenes (the NeRF paper's 2 and 6).
  double near = 2.0;
  double far = 6.0;

  void Check() const;
};

// One transforms_*.json, parsed and checked: the poses are in our camera convention.
struct BlenderFrame {
  std::string file_path;  // as written, ".png" added where it has no extension
  Eigen::Matrix4d world_from_cam;
};
struct BlenderTransforms {
  double camera_angle_x = 0;
  std::vector<BlenderFrame> frames;
};
// Throws InputError naming `path` (and the frame) for invalid JSON, a missing field, an angle out of
// (0, pi) or a transform that is not a camera pose.
BlenderTransforms ParseBlenderTransforms(const std::string& text, const std::string& path);

// Reads transforms_train.json (required), transforms_val.json and transforms_test.json (optional).
Scene LoadBlenderScene(const std::string& scene_dir, const BlenderOptions& options = BlenderOptions());

}  // namespace nerf

#endif  // DATASETS_BLENDER_LOADER_H_
