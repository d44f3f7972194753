#include "nerf/trainer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "nerf/jet_eval.h"
#include "nerf/kernels.h"
#include "util/error.h"

namespace nerf {

void TrainOptions::Check() const {
  if (batch_rays < 1) throw InputError(StrCat("batch_rays must be >= 1, got ", batch_rays));
  if (!(learning_rate > 0)) throw InputError(StrCat("learning_rate must be > 0"));
  if (!(lrate_decay > 0)) throw InputError(StrCat("lrate_decay must be > 0"));
  if (precrop_iters < 0) throw InputError("precrop_iters must be >= 0");
  if (!(precrop_frac > 0 && precrop_frac <= 1)) throw InputError("precrop_frac must be in (0, 1]");
  if (chunk_rays < 1) throw InputError("chunk_rays must be >= 1");
}

NerfTrainer::NerfTrainer(const NerfModelConfig& model, const TrainOptions& options,
                         const PreparedScene* scene)
    : model_(model),
      options_((options.Check(), options)),
      scene_(scene),
      train_views_(scene->ViewsInSplit(Split::kTrain)),
      renderer_(model),
      params_(renderer_.n_params()),
      grads_(renderer_.n_params()),
      adam_(renderer_.n_params()),
      rng_(options.seed, 0xFFFFFFFFull) {
  CheckInput(!train_views_.empty(), "scene", "has no training views");
  for (int v : train_views_) {
    CheckInput(!scene->views[v].rgb.pixels.empty(), scene->views[v].name,
               "training view has no pixels loaded");
  }
  renderer_.Initialize(options.seed, params_.data());
  threads_.resize(omp_get_max_threads());
  for (ThreadState& t : threads_) t.grads.resize(renderer_.n_params());
}

void NerfTrainer::ShuffleAllRays() {
  if (all_rays_.empty()) {
    for (size_t k = 0; k < train_views_.size(); ++k) {
      const PinholeCamera& camera = scene_->views[train_views_[k]].camera;
      const uint64_t n = static_cast<uint64_t>(camera.width) * camera.height;
      for (uint64_t p = 0; p < n; ++p) all_rays_.push_back((static_cast<uint64_t>(k) << 32) | p);
    }
  }
  for (size_t i = all_rays_.size() - 1; i > 0; --i) std::swap(all_rays_[i], all_rays_[rng_.Below(i + 1)]);
  next_ray_ = 0;
}

void NerfTrainer::SampleBatch() {
  const int n = options_.batch_rays;
  rays_.resize(n);
  targets_.resize(3 * n);
  ray_ids_.resize(n);
  auto add = [&](int slot, int view_index, int x, int y) {
    const PreparedView& view = scene_->views[view_index];
    rays_[slot] = CastRay<float>(CameraRay(view.camera, view.world_from_cam, x, y, scene_->space));
    for (int c = 0; c < 3; ++c) targets_[3 * slot + c] = view.rgb.at(x, y, c);
    ray_ids_[slot] = static_cast<uint64_t>(adam_.step()) * n + slot;
  };
  if (!options_.no_batching) {
    for (int k = 0; k < n; ++k) {
      if (next_ray_ >= all_rays_.size()) ShuffleAllRays();
      const uint64_t code = all_rays_[next_ray_++];
      const int view_index = train_views_[code >> 32];
      const int width = scene_->views[view_index].camera.width;
      const uint32_t pixel = static_cast<uint32_t>(code & 0xFFFFFFFFu);
      add(k, view_index, pixel % width, pixel / width);
    }
    return;
  }
  // One random image; pixels without replacement, from the centre crop during the first steps.
  const int view_index = train_views_[rng_.Below(train_views_.size())];
  const PinholeCamera& camera = scene_->views[view_index].camera;
  int x0 = 0, y0 = 0, w = camera.width, h = camera.height;
  if (adam_.step() < options_.precrop_iters) {
    const int dw = static_cast<int>(camera.width / 2 * options_.precrop_frac);
    const int dh = static_cast<int>(camera.height / 2 * options_.precrop_frac);
    x0 = camera.width / 2 - dw;
    y0 = camera.height / 2 - dh;
    w = 2 * dw;
    h = 2 * dh;
  }
  pixel_pool_.resize(static_cast<size_t>(w) * h);
  for (size_t p = 0; p < pixel_pool_.size(); ++p) pixel_pool_[p] = static_cast<uint32_t>(p);
  const int take = std::min<int>(n, pixel_pool_.size());
  for (int k = 0; k < n; ++k) {
    // Partial Fisher-Yates: the first `take` draws are distinct; beyond that pixels repeat.
    const size_t remaining = pixel_pool_.size() - (k % take);
    const size_t pick = (k % take) + rng_.Below(remaining);
    std::swap(pixel_pool_[k % take], pixel_pool_[pick]);
    const uint32_t p = pixel_pool_[k % take];
    add(k, view_index, x0 + p % w, y0 + p / w);
  }
}

StepStats NerfTrainer::Step() {
  SampleBatch();
  const int n = options_.batch_rays;
  const int chunk = options_.chunk_rays;
  const int n_chunks = (n + chunk - 1) / chunk;
  const bool fine = renderer_.has_fine();
  std::vector<double> chunk_mse_coarse(n_chunks, 0.0), chunk_mse_fine(n_chunks, 0.0);
  const float inv_count = 1.0f / (3.0f * n);  // MSE averages over rays and channels

#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
    std::fill(state.grads.begin(), state.grads.end(), 0.0f);
#pragma omp for schedule(static)
    for (int c = 0; c < n_chunks; ++c) {
      const int first = c * chunk;
      const int count = std::min(chunk, n - first);
      state.coarse.resize(count);
      state.fine.resize(count);
      state.d_coarse.resize(3 * count);
      state.d_fine.resize(3 * count);
      renderer_.Forward(params_.data(), &rays_[first], count, &ray_ids_[first], options_.seed,
                        RenderMode{true, true}, &state.workspace, state.coarse.data(),
                        fine ? state.fine.data() : nullptr);
      double se_coarse = 0, se_fine = 0;
      for (int r = 0; r < count; ++r) {
        for (int ch = 0; ch < 3; ++ch) {
          const SquaredError loss{targets_[3 * (first + r) + ch]};
          float value;
          state.d_coarse[3 * r + ch] = Derivative1(loss, state.coarse[r].rgb[ch], &value) * inv_count;
          se_coarse += value;
          if (fine) {
            state.d_fine[3 * r + ch] = Derivative1(loss, state.fine[r].rgb[ch], &value) * inv_count;
            se_fine += value;
          }
        }
      }
      chunk_mse_coarse[c] = se_coarse * inv_count;
      chunk_mse_fine[c] = se_fine * inv_count;
      renderer_.Backward(params_.data(), &state.workspace, state.d_coarse.data(),
                         state.d_fine.data(), state.grads.data());
    }
  }
  // Sum the per-thread gradients in a fixed order.
  std::fill(grads_.begin(), grads_.end(), 0.0f);
  for (const ThreadState& state : threads_) {
    for (size_t i = 0; i < grads_.size(); ++i) grads_[i] += state.grads[i];
  }
  StepStats stats;
  double mse_coarse = 0, mse_fine = 0;
  for (int c = 0; c < n_chunks; ++c) {
    mse_coarse += chunk_mse_coarse[c];
    mse_fine += chunk_mse_fine[c];
  }
  stats.loss = mse_coarse + mse_fine;
  stats.psnr = -10.0 * std::log10(fine ? mse_fine : mse_coarse);
  stats.learning_rate =
      DecayedLearningRate(options_.learning_rate, options_.lrate_decay, adam_.step());
  adam_.Step(stats.learning_rate, grads_.data(), params_.data());
  return stats;
}

}  // namespace nerf
