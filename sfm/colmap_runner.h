// Runs the colmap executable (Debian's colmap package, CPU only, headless): feature extraction with
// one shared camera, exhaustive or sequential matching, the incremental mapper. Each stage's output
// goes to WORK_DIR/<stage>.log; progress is shown per stage from COLMAP's own log lines.
#ifndef SFM_COLMAP_RUNNER_H_
#define SFM_COLMAP_RUNNER_H_

#include <functional>
#include <string>
#include <vector>

namespace nerf {

struct ColmapOptions {
  std::string executable = "colmap";
  // SIFT on images downscaled to this size (longest side): COLMAP's default 3200 makes feature
  // extraction on 12-megapixel photos several times slower for no gain in pose accuracy on
  // NeRF-style captures.
  int max_image_size = 1600;
  // COLMAP default 8192 (about 12k with second orientations): matching 20 photos then takes 2.5 min
  // on 2 cores; 4096 keeps fern within the accuracy goals in well under half the time.
  int max_num_features = 4096;
  // COLMAP's default -1 doubles the image before the first octave: 4x the pixels of the SIFT image,
  // most of the extraction time, for the finest-scale features - the ones COLMAP drops first when
  // an image has more than max_num_features.
  int first_octave = 0;
  // COLMAP default 2: a second descriptor for keypoints with two dominant orientations, ~1.5x the
  // descriptors to match. One is enough for photos taken upright, as NeRF captures are.
  int max_num_orientations = 1;
  std::string matcher = "auto";     // exhaustive | sequential | auto (exhaustive up to 100 images)
  std::string camera_model = "SIMPLE_RADIAL";
  int num_threads = 0;              // 0: all cores
  void Check() const;               // throws InputError
  std::string ChosenMatcher(size_t n_images) const;
};

struct ColmapStageReport {
  std::string name;
  double seconds = 0;
};

// Runs the three stages on `image_dir`, writing WORK_DIR/database.db and WORK_DIR/sparse/N.
// Throws InputError naming the stage and its log on failure or when colmap is missing.
std::vector<ColmapStageReport> RunColmap(const std::string& image_dir, size_t n_images,
                                         const std::string& work_dir, const ColmapOptions& options);

// Checks that the executable runs; throws InputError with the package to install otherwise.
void CheckColmapAvailable(const std::string& executable);

}  // namespace nerf

#endif  // SFM_COLMAP_RUNNER_H_
