// The fast model's ray source, one of its parts (nerf/models/fast/fast_model.h): a step's rays
// from the training views (shuffled epochs, or the error map's mined rays where
// FastModelConfig::error_sampling > 0), each with its lattice jitter, the background it is
// composited on and its target seen on that background.
#ifndef NERF_MODELS_FAST_FAST_RAY_SOURCE_H_
#define NERF_MODELS_FAST_FAST_RAY_SOURCE_H_

#include <memory>
#include <vector>

#include "nerf/cameras/error_map.h"
#include "nerf/cameras/ray_batch.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/fast/fast_model_config.h"

namespace nerf {

class FastRaySource {
 public:
  // The training views' rays. `scene` must outlive the source; its pixels are read from the first
  // Draw on (a model loaded to render has none).
  FastRaySource(const FastModelConfig& config, const PreparedScene* scene);
  // The rays of one view only, shuffled, with no error map: what a pose fit draws.
  static FastRaySource OfView(const FastModelConfig& config, const PreparedScene* scene, int view);

  // n_rays rays for training step `step` into *batch, their jitter (one per ray, in [0, 1)) into
  // *jitter, and into *samples their targets, backgrounds (empty: composited on black) and ray
  // weights (empty: all 1).
  void Draw(int n_rays, int64_t step, RayBatch* batch, std::vector<float>* jitter, FastSamples* samples);
  // With an error map, a buffer for the squared errors of n_rays rays of the last Draw, which
  // RecordErrors hands to the map; null without one.
  float* ErrorBuffer(int n_rays);
  void RecordErrors(const RayBatch& batch, int n_rays);
  // Whether the rays are composited on random backgrounds (TrainsOnRandomBackgrounds).
  bool random_backgrounds() const { return random_backgrounds_; }

 private:
  FastRaySource(const FastModelConfig& config, const PreparedScene* scene, std::vector<int> views);

  const PreparedScene* scene_;
  uint64_t seed_;          // the per-ray streams' (jitter, backgrounds)
  uint64_t sampler_seed_;  // the draw's
  double error_sampling_, error_sampling_correction_;
  bool random_backgrounds_;
  std::vector<int> views_;  // empty: the training split
  std::unique_ptr<RayBatchSampler> sampler_;
  std::unique_ptr<ErrorMapSampler> error_sampler_;  // instead of sampler_ where error_sampling > 0
  std::vector<float> squared_errors_;               // per ray of the step, for error_sampler_
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_RAY_SOURCE_H_
