// Runs the colmap executable (Debian's colmap package, CPU only, headless): feature extraction with
// one shared camera, exhaustive, sequential or vocabulary-tree matching, the incremental mapper. Each stage's output
// goes to WORK_DIR/<stage>.log; progress is shown per stage from COLMAP's own log lines.
#ifndef SFM_COLMAP_RUNNER_H_
#define SFM_COLMAP_RUNNER_H_

#include <functional>
#include <string>
#include <vector>

#include "util/error.h"
#include "util/stop_request.h"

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
  std::string camera_model = "SIMPLE_RADIAL";
  int num_threads = 0;              // 0: all cores
  // Vocabulary tree built from the scene's own features (sequential and vocab_tree matching).
  // COLMAP's default 65536 words take minutes of k-means on two cores; a few hundred photos with
  // ~1k features each need far fewer words to find their neighbours.
  int vocab_tree_words = 1024;
  int vocab_tree_iterations = 3;    // k-means iterations (COLMAP default 11)
  // vocab_tree matching: each photo with its this many most similar photos (COLMAP default 100).
  int retrieval_neighbours = 15;
  // sequential matching: each photo with the next `sequential_overlap` (COLMAP default 10), and loop
  // detection every `loop_detection_period` photos against its `loop_detection_images` most
  // similar (COLMAP defaults 10 and 50).
  int sequential_overlap = 10;
  int loop_detection_period = 10;
  int loop_detection_images = 30;
  void Check() const;               // throws InputError
};

struct ColmapStageReport {
  std::string name;
  double seconds = 0;
};

// Runs the stages on `image_dir` with `matcher` (exhaustive | sequential | vocab_tree; the latter
// two build WORK_DIR/vocab_tree.bin first), writing WORK_DIR/database.db and WORK_DIR/sparse/N.
// A COLMAP stage that exited non-zero; `stage` is its name ("mapper", ...).
class ColmapStageError : public InputError {
 public:
  ColmapStageError(const std::string& stage, const std::string& message) : InputError(message), stage(stage) {}
  std::string stage;
};

// A stop (util/stop_request.h) during `stage`: COLMAP was ended; its outputs are partial.
class ColmapInterrupted : public Interrupted {
 public:
  explicit ColmapInterrupted(const std::string& stage)
      : Interrupted(StrCat("stopped during COLMAP ", stage)), stage(stage) {}
  std::string stage;
};

// Throws ColmapStageError naming the stage and its log on failure, InputError when colmap is missing.
std::vector<ColmapStageReport> RunColmap(const std::string& image_dir, size_t n_images, const std::string& matcher,
                                         const std::string& work_dir, const ColmapOptions& options);

// Checks that the executable runs; throws InputError with the package to install otherwise.
void CheckColmapAvailable(const std::string& executable);

}  // namespace nerf

#endif  // SFM_COLMAP_RUNNER_H_
