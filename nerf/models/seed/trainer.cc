#include "nerf/models/seed/trainer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/core/rendered_image.h"
#include "util/error.h"

namespace nerf {

void TrainOptions::Check() const { CheckOptionValues(*this); }

NerfTrainer::NerfTrainer(const NerfModelConfig& model, const TrainOptions& options,
                         const PreparedScene* scene)
    : model_(model),
      options_((options.Check(), options)),
      renderer_(model),
      params_(renderer_.n_params()),
      grads_(renderer_.n_params()),
      adam_(renderer_.n_params()),
      scene_(scene) {
  renderer_.Initialize(options.seed, params_.data());
  threads_.resize(omp_get_max_threads());
  for (ThreadState& t : threads_) t.grads.resize(renderer_.n_params());
}

StepStats NerfTrainer::Step() {
  if (!sampler_) {
    sampler_ = std::make_unique<RayBatchSampler>(
        scene_, RayBatchOptions{options_.no_batching, options_.precrop_iters, options_.precrop_frac,
                                options_.seed});
  }
  const int n = options_.batch_rays;
  sampler_->Sample(n, adam_.step(), &batch_);
  const int chunk = options_.chunk_rays;
  const int n_chunks = (n + chunk - 1) / chunk;
  std::vector<SeedLossTerms> chunk_terms(n_chunks);
#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
    std::fill(state.grads.begin(), state.grads.end(), 0.0f);
#pragma omp for schedule(static)
    for (int c = 0; c < n_chunks; ++c) {
      const int first = c * chunk;
      chunk_terms[c] = SeedChunkLossAndBackward(renderer_, params_.data(), batch_, first, std::min(chunk, n - first),
                                                options_.seed, &state.loss, state.grads.data());
    }
  }
  // Sum the per-thread gradients in a fixed order.
  std::fill(grads_.begin(), grads_.end(), 0.0f);
  for (const ThreadState& state : threads_) {
    for (size_t i = 0; i < grads_.size(); ++i) grads_[i] += state.grads[i];
  }
  StepStats stats;
  double se_coarse = 0, se_fine = 0;
  for (const SeedLossTerms& terms : chunk_terms) {
    se_coarse += terms.squared_error_coarse;
    se_fine += terms.squared_error_fine;
  }
  const double mse_coarse = se_coarse / (3.0 * n), mse_fine = se_fine / (3.0 * n);
  stats.loss = mse_coarse + mse_fine;
  stats.psnr = Psnr(renderer_.has_fine() ? mse_fine : mse_coarse);
  stats.learning_rate =
      DecayedLearningRate(options_.learning_rate, options_.lrate_decay, adam_.step());
  stats.non_finite = NonFiniteStage(stats.loss, grads_.data(), grads_.size());
  if (stats.non_finite.empty()) adam_.Step(stats.learning_rate, grads_.data(), params_.data());
  return stats;
}

}  // namespace nerf
