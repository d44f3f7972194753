// Scene: what every loader returns and every later stage reads.
//
// Poses are `world_from_cam` in OUR convention (camera-to-world, OpenGL camera axes: x right, y up,
// looking down -z); see datasets/camera_conventions.h, the only place other conventions are converted.
#ifndef DATASETS_SCENE_H_
#define DATASETS_SCENE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/image.h"

namespace nerf {

// Pinhole intrinsics in pixels of the loaded (possibly downscaled) image.
struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
};

enum class SceneKind {
  kForwardFacing,  // real capture, all cameras looking roughly the same way (LLFF)
  k360,            // real capture, cameras around the object
  kSynthetic,      // rendered (Blender), RGBA with a known empty background
};
const char* SceneKindName(SceneKind kind);

enum class Split { kTrain, kVal, kTest };
const char* SplitName(Split split);

struct View {
  std::string name;        // file name of the image
  std::string image_path;  // absolute or relative path it was (or is to be) read from
  PinholeCamera camera;
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  double near = 0.0;  // per-view depth bounds (LLFF); the scene's bounds where the format has none
  double far = 0.0;
  Split split = Split::kTrain;
  Image image;  // empty when the loader was asked not to read pixels
};

struct Scene {
  std::string source;  // folder it was loaded from
  SceneKind kind = SceneKind::kForwardFacing;
  std::vector<View> views;
  double near = 0.0;  // over all views
  double far = 0.0;
  bool has_alpha = false;  // images are RGBA (synthetic data)

  std::vector<int> ViewsInSplit(Split split) const;
};

// Classifies a real capture from its cameras: forward-facing when every viewing direction lies within
// 45 degrees of the mean viewing direction, 360 otherwise.
SceneKind ClassifyCameraLayout(const std::vector<Eigen::Matrix4d>& world_from_cams);

}  // namespace nerf

#endif  // DATASETS_SCENE_H_
