#include "nerf/models/fast/fast_ray_source.h"

#include <utility>

#include "nerf/core/random.h"

namespace nerf {

FastRaySource::FastRaySource(const FastModelConfig& config, const PreparedScene* scene)
    : FastRaySource(config, scene, {}) {}

FastRaySource::FastRaySource(const FastModelConfig& config, const PreparedScene* scene, std::vector<int> views)
    : scene_(scene),
      seed_(config.seed),
      sampler_seed_(config.seed),
      error_sampling_(views.empty() ? config.error_sampling : 0.0),
      error_sampling_correction_(config.error_sampling_correction),
      random_backgrounds_(TrainsOnRandomBackgrounds(config, *scene)),
      views_(std::move(views)) {}

FastRaySource FastRaySource::OfView(const FastModelConfig& config, const PreparedScene* scene, int view) {
  FastRaySource source(config, scene, {view});
  source.sampler_seed_ = config.seed + 1;  // not the training rays' draw
  return source;
}

void FastRaySource::Draw(int n_rays, int64_t step, RayBatch* batch, std::vector<float>* jitter, FastSamples* samples) {
  if (!sampler_ && !error_sampler_) {  // made on first use: a model loaded to render has no pixels
    if (error_sampling_ > 0) {
      ErrorMapOptions options;
      options.mined_fraction = error_sampling_;
      options.correction = error_sampling_correction_;
      options.seed = sampler_seed_;
      error_sampler_ = std::make_unique<ErrorMapSampler>(scene_, options);
    } else {
      sampler_ = std::make_unique<RayBatchSampler>(scene_, RayBatchOptions{false, 0, 0.5, sampler_seed_, views_});
    }
  }
  if (error_sampler_) {
    error_sampler_->Sample(n_rays, batch, &samples->ray_weights);
  } else {
    sampler_->Sample(n_rays, step, batch);
    samples->ray_weights.clear();
  }
  // Per ray: its lattice's jitter, the background it is composited on, and its target seen on that
  // background (the target pixel is stored composited on white: c a + (1 - a) -> c a + b (1 - a)).
  const bool composite_on_background = scene_->white_background || random_backgrounds_;
  jitter->resize(n_rays);
  samples->backgrounds.assign(composite_on_background ? 3 * n_rays : 0, 1.0f);
  samples->targets.assign(batch->targets.begin(), batch->targets.end());
#pragma omp parallel for schedule(static)
  for (int r = 0; r < n_rays; ++r) {
    RandomStream random(seed_, batch->ray_ids[r]);
    (*jitter)[r] = random.Uniform();
    if (!random_backgrounds_) continue;
    for (int c = 0; c < 3; ++c) {
      samples->backgrounds[3 * r + c] = static_cast<float>(random.Uniform());
      samples->targets[3 * r + c] += (samples->backgrounds[3 * r + c] - 1.0f) * (1.0f - batch->alphas[r]);
    }
  }
}

float* FastRaySource::ErrorBuffer(int n_rays) {
  if (!error_sampler_) return nullptr;
  squared_errors_.resize(n_rays);
  return squared_errors_.data();
}

void FastRaySource::RecordErrors(const RayBatch& batch, int n_rays) {
  if (error_sampler_) error_sampler_->Record(batch, squared_errors_.data(), n_rays);
}

}  // namespace nerf
