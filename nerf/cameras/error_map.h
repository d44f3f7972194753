// Draws training rays where the field is most wrong, as instant-ngp's error map and Soft Mining
// (Kheradmand et al., "Accelerating Neural Field Training via Soft Mining", CVPR 2024) do.
//
// Each training view is cut into cells of kCellPixels x kCellPixels pixels. A cell's error is a
// running mean of the RMS residuals of the rays drawn from it (every cell starts at 1, the largest
// residual, so cells never drawn are drawn first). A ray's cell is drawn with probability
//
//   p(cell) = (1 - mined_fraction) area(cell) / pixels + mined_fraction error(cell) / sum of errors
//
// and its pixel uniformly within the cell. The loss weighs each ray by (p_uniform / p)^correction,
// normalised to a mean of 1 over the batch: correction 1 is importance sampling (the gradient the
// uniform rays would give in expectation, with less variance where the residual tracks the
// gradient, whose size per ray is the residual's), 0 trains on the mined rays as they come.
// Checkpoints do not hold the map: a resumed run starts it afresh. On lego it gained nothing
// (docs/EVIDENCE.md), so the fast model draws shuffled epochs unless fast.error_sampling is set.
#ifndef NERF_CAMERAS_ERROR_MAP_H_
#define NERF_CAMERAS_ERROR_MAP_H_

#include <cstdint>
#include <vector>

#include "nerf/cameras/ray_batch.h"
#include "nerf/cameras/scene_setup.h"

namespace nerf {

struct ErrorMapOptions {
  double mined_fraction = 0.5;  // of the draw, in proportion to the error; the rest in proportion to area
  double correction = 0.6;      // exponent of the loss weights (Soft Mining's alpha)
  double error_update = 0.25;   // a new ray's share in its cell's running mean
  int rebuild_interval = 4;     // batches between rebuilds of the cells' distribution
  uint64_t seed = 0;
  std::vector<int> views;  // the views to draw from (indices into the scene); empty: the training split
  void Check() const;
};

class ErrorMapSampler {
 public:
  static constexpr int kCellPixels = 8;

  ErrorMapSampler(const PreparedScene* scene, const ErrorMapOptions& options);
  // n rays into *batch, and their loss weights (mean 1) into *loss_weights.
  void Sample(int n, RayBatch* batch, std::vector<float>* loss_weights);
  // The squared residuals (summed over the channels) of rays [0, n) of `batch`, as drawn by Sample.
  void Record(const RayBatch& batch, const float* squared_errors, int n);

  // For tests: the probability of drawing pixel (x, y) of scene view `view_index` in the current
  // distribution, and the cell's running error.
  double PixelProbability(int view_index, int x, int y) const;
  float CellError(int view_index, int x, int y) const;

 private:
  struct ViewCells {
    int view_index = 0, cells_x = 0, cells_y = 0;
    size_t first_cell = 0;
  };
  size_t CellOf(int view_index, int x, int y) const;
  void Rebuild();

  const PreparedScene* scene_;
  ErrorMapOptions options_;
  std::vector<ViewCells> views_;
  std::vector<int> slot_of_view_;  // scene view index -> index into views_, -1 when not drawn from
  std::vector<int> cell_view_;     // per cell: index into views_
  std::vector<float> area_, error_;
  std::vector<double> cumulative_;  // cumulative_[c + 1] - cumulative_[c]: p(cell c)
  double pixels_ = 0;
  int batches_since_rebuild_ = 0;
  uint64_t next_id_ = 0;
};

}  // namespace nerf

#endif  // NERF_CAMERAS_ERROR_MAP_H_
