// Draws the training rays of a step with their target colours, as nerf-pytorch does:
//   batching: rays from all training images in a fresh random order each epoch;
//   no_batching: one random image per step, pixels drawn without replacement, from the centre crop
//   during the first precrop_iters steps.
#ifndef NERF_CAMERAS_RAY_BATCH_H_
#define NERF_CAMERAS_RAY_BATCH_H_

#include <cstdint>
#include <vector>

#include "nerf/cameras/rays.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/core/random.h"

namespace nerf {

struct RayBatchOptions {
  bool no_batching = false;
  int precrop_iters = 0;
  double precrop_frac = 0.5;
  uint64_t seed = 0;
  std::vector<int> views;  // the views to draw from (indices into the scene); empty: the training split
};

struct RayBatch {
  std::vector<Ray<float>> rays;
  std::vector<float> targets;     // 3 per ray
  std::vector<float> alphas;      // 1 per ray: the target pixel's alpha (1 where the data has none)
  std::vector<uint64_t> ray_ids;  // unique per ray and step: keys of the per-ray random streams
  std::vector<int> views;         // 1 per ray: the view (index into the scene) it comes from
  std::vector<float> pixels;      // 2 per ray: its pixel (i, j)
};

// Writes the ray through pixel (x, y) of scene view `view_index`, its target, alpha, id, view and
// pixel, to slot `slot` of *batch (whose vectors are sized for it).
void FillRay(const PreparedScene& scene, int slot, uint64_t ray_id, int view_index, int x, int y, RayBatch* batch);

// Resizes every vector of *batch to n rays.
void ResizeRayBatch(int n, RayBatch* batch);

class RayBatchSampler {
 public:
  RayBatchSampler(const PreparedScene* scene, const RayBatchOptions& options);
  void Sample(int n_rays, int64_t step, RayBatch* batch);

 private:
  // The next n rays of the shuffled epochs, as (view << 32) | pixel codes.
  void NextShuffledRays(int n, std::vector<uint64_t>* codes);
  const PreparedScene* scene_;
  RayBatchOptions options_;
  std::vector<int> train_views_;
  RandomStream rng_;
  std::vector<uint64_t> all_rays_;  // (view << 32) | pixel
  size_t next_ray_ = 0;
  std::vector<size_t> picks_;    // NextShuffledRays' scratch
  std::vector<uint64_t> codes_;  // Sample's scratch
  std::vector<uint32_t> pixel_pool_;
  uint64_t next_id_ = 0;
};

}  // namespace nerf

#endif  // NERF_CAMERAS_RAY_BATCH_H_
