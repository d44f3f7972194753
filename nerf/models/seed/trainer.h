// The training loop of the seed NeRF: batches of random rays, coarse + fine MSE, reverse-mode
// gradients, Adam with nerf-pytorch's exponential learning-rate decay.
//
// Rays are split into chunks of `chunk_rays`; the two cores each take chunks and accumulate into
// their own gradient buffer, summed after the batch (no shared writes, no races). With a fixed seed
// and thread count the run is deterministic.
#ifndef NERF_MODELS_SEED_TRAINER_H_
#define NERF_MODELS_SEED_TRAINER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nerf/cameras/ray_batch.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/core/step_stats.h"
#include "nerf/models/seed/nerf_renderer.h"
#include "nerf/models/seed/seed_loss.h"
#include "nerf/optim/adam.h"

namespace nerf {

struct TrainOptions {
  int batch_rays = 1024;        // N_rand: rays per step
  double learning_rate = 5e-4;  // lrate
  double lrate_decay = 250;     // thousands of steps over which the rate falls 10x
  bool no_batching = false;     // true: each step's rays come from one random image
  int precrop_iters = 0;        // steps that sample only the centre crop (no_batching only)
  double precrop_frac = 0.5;    // side of that crop as a fraction of the image
  uint64_t seed = 0;
  int chunk_rays = 32;  // rays per work item: bounds the per-thread working set
  void Check() const;   // throws InputError naming the option
};

// Keys (nerf-pytorch's option names), ranges and help (nerf/core/options.h).
template <typename V>
void VisitOptions(V& v, TrainOptions* c) {
  v.Number("N_rand", &c->batch_rays, 1, 1 << 20, "rays per training step");
  v.Number("lrate", &c->learning_rate, 1e-9, 10, "Adam's learning rate at the start");
  v.Number("lrate_decay", &c->lrate_decay, 1e-6, 1e9, "thousands of steps over which the learning rate falls 10x");
  v.Flag("no_batching", &c->no_batching, "each step's rays come from one random image");
  v.Number("precrop_iters", &c->precrop_iters, 0, 1e9, "first steps sample only the image centre (no_batching)");
  v.Number("precrop_frac", &c->precrop_frac, 1e-3, 1, "side of that centre crop, as a fraction of the image");
  v.Number("chunk_rays", &c->chunk_rays, 1, 1 << 16, "rays per work item (bounds each thread's working set)");
}

class NerfTrainer {
 public:
  NerfTrainer(const NerfModelConfig& model, const TrainOptions& options, const PreparedScene* scene);

  StepStats Step();

  const NerfRenderer<float>& renderer() const { return renderer_; }
  std::vector<float>& params() { return params_; }
  const std::vector<float>& params() const { return params_; }
  Adam& adam() { return adam_; }
  const Adam& adam() const { return adam_; }
  int64_t step() const { return adam_.step(); }
  // The last step's rays and the gradient it gave Adam: what the tests check against
  // SeedBatchLossAndGradient.
  const RayBatch& last_batch() const { return batch_; }
  const std::vector<float>& last_gradient() const { return grads_; }

 private:
  struct ThreadState {
    SeedLossWorkspace<float> loss;
    std::vector<float> grads;
  };

  NerfModelConfig model_;
  TrainOptions options_;
  NerfRenderer<float> renderer_;
  std::vector<float> params_, grads_;
  Adam adam_;
  const PreparedScene* scene_;
  std::unique_ptr<RayBatchSampler> sampler_;  // made at the first step (needs the images)
  RayBatch batch_;
  std::vector<ThreadState> threads_;
};

}  // namespace nerf

#endif  // NERF_MODELS_SEED_TRAINER_H_
