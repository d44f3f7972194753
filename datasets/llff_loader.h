// LLFF scenes: `poses_bounds.npy` + `images/` (or a downscaled `images_N/`).
//
// poses_bounds.npy is an N x 17 float64 array, one row per image in sorted file-name order: a 3x5
// matrix [R | c | hwf] flattened row-major, rotation columns [down, right, backwards], camera centre
// c, hwf = (height, width, focal) of the full-resolution images, then the near and far depth bounds.
#ifndef DATASETS_LLFF_LOADER_H_
#define DATASETS_LLFF_LOADER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "datasets/camera_conventions.h"
#include "datasets/image.h"
#include "datasets/npy.h"
#include "datasets/scene.h"

namespace nerf {

struct LlffPosesBounds {
  std::vector<Matrix35d> poses;        // LLFF layout, as in the file
  std::vector<Eigen::Vector2d> bounds;  // (near, far) per view
};

// Throws InputError naming the file when it is missing, malformed or not N x 17.
LlffPosesBounds ReadLlffPosesBounds(const std::string& path);
// The same from the parsed array; `path` names it in errors.
LlffPosesBounds PosesBoundsFromNpy(const NpyArray& array, const std::string& path);

// View i's camera (intrinsics for an image of `size`, the pose in our convention) and bounds from
// row i; throws InputError naming `path` and the row for a pose that is not a camera.
void SetLlffCamera(const LlffPosesBounds& poses_bounds, size_t i, const ImageSize& size, const std::string& path,
                   View* view);
void WriteLlffPosesBounds(const std::string& path, const LlffPosesBounds& poses_bounds);

struct LlffOptions {
  // Which image folder to read: 1 reads `images/`, N > 1 reads `images_N/` (which must exist).
  int downsample = 1;
  // Every `holdout`-th view (0, N, 2N, ...) goes to the test split, as in nerf-pytorch; 0: none.
  int holdout = 8;
  // false: read image sizes only, leave View::image empty.
  bool load_images = true;

  void Check() const;  // throws InputError on out-of-range values
};

// Reads an LLFF scene folder. Intrinsics are scaled to the loaded images: fx = focal * W / hwf_W.
Scene LoadLlffScene(const std::string& scene_dir, const LlffOptions& options = LlffOptions());

// Sorted image files (by extension) of a folder; throws InputError if the folder does not exist.
std::vector<std::string> ListImageFiles(const std::string& folder);

// Real photos train at most this large (pixels per image): 800x533 photos (a 360 capture) stay
// as they are, 1008x756 and 4032x3024 ones go to 504x378 (LLFF's 1/8 set, what NeRF papers
// evaluate fern at), 1920x1080 video frames to 960x540.
constexpr double kMaxTrainingPixels = 0.6e6;

// The smallest factor N in 1, 2, 4, 8, ... with (width / N) x (height / N) <= kMaxTrainingPixels.
int TrainingDownscaleFactor(int width, int height);

// The image folder `nerf train` reads by default (N of images_N, 1 for images/): of those present,
// the largest with at most kMaxTrainingPixels, else the smallest. Throws InputError if none.
int DefaultLlffDownsample(const std::string& scene_dir);

}  // namespace nerf

#endif  // DATASETS_LLFF_LOADER_H_
