#include "nerf/cameras/ray_batch.h"

#include <algorithm>

#include "util/error.h"

namespace nerf {

RayBatchSampler::RayBatchSampler(const PreparedScene* scene, const RayBatchOptions& options)
    : scene_(scene), options_(options),
      train_views_(options.views.empty() ? scene->ViewsInSplit(Split::kTrain) : options.views),
      rng_(options.seed, 0xFFFFFFFFull) {
  CheckInput(!train_views_.empty(), "scene", "has no training views");
  for (int v : train_views_) {
    CheckInput(!scene->views[v].rgb.pixels.empty(), scene->views[v].name,
               "training view has no pixels loaded");
  }
}

uint64_t RayBatchSampler::NextShuffledRay() {
  if (all_rays_.empty()) {
    size_t total = 0;
    for (int v : train_views_) {
      total += static_cast<size_t>(scene_->views[v].camera.width) * scene_->views[v].camera.height;
    }
    all_rays_.reserve(total);
    for (size_t k = 0; k < train_views_.size(); ++k) {
      const PinholeCamera& camera = scene_->views[train_views_[k]].camera;
      const uint64_t n = static_cast<uint64_t>(camera.width) * camera.height;
      for (uint64_t p = 0; p < n; ++p) all_rays_.push_back((static_cast<uint64_t>(k) << 32) | p);
    }
  }
  if (next_ray_ >= all_rays_.size()) next_ray_ = 0;
  // Fisher-Yates one draw at a time: position i takes a uniform pick of the rays not yet drawn this
  // epoch. The epoch's order is a uniform permutation, as with a shuffle up front, without the
  // seconds a 64 M-ray shuffle takes before the first step.
  const size_t i = next_ray_++;
  std::swap(all_rays_[i], all_rays_[i + rng_.Below(all_rays_.size() - i)]);
  return all_rays_[i];
}

void RayBatchSampler::Sample(int n, int64_t step, RayBatch* batch) {
  batch->rays.resize(n);
  batch->targets.resize(3 * n);
  batch->alphas.resize(n);
  batch->ray_ids.resize(n);
  batch->views.resize(n);
  batch->pixels.resize(2 * n);
  auto add = [&](int slot, int view_index, int x, int y) {
    const PreparedView& view = scene_->views[view_index];
    batch->rays[slot] = CastRay<float>(CameraRay(view.camera, view.world_from_cam, x, y, scene_->space));
    for (int c = 0; c < 3; ++c) batch->targets[3 * slot + c] = view.rgb.at(x, y, c);
    const size_t pixel = static_cast<size_t>(y) * view.camera.width + x;
    batch->alphas[slot] = view.alpha.empty() ? 1.0f : view.alpha[pixel];
    batch->ray_ids[slot] = next_id_++;
    batch->views[slot] = view_index;
    batch->pixels[2 * slot] = static_cast<float>(x);
    batch->pixels[2 * slot + 1] = static_cast<float>(y);
  };
  if (!options_.no_batching) {
    for (int k = 0; k < n; ++k) {
      const uint64_t code = NextShuffledRay();
      const int view_index = train_views_[code >> 32];
      const int width = scene_->views[view_index].camera.width;
      const uint32_t pixel = static_cast<uint32_t>(code & 0xFFFFFFFFu);
      add(k, view_index, pixel % width, pixel / width);
    }
    return;
  }
  const int view_index = train_views_[rng_.Below(train_views_.size())];
  const PinholeCamera& camera = scene_->views[view_index].camera;
  int x0 = 0, y0 = 0, w = camera.width, h = camera.height;
  if (step < options_.precrop_iters) {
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
    // Partial Fisher-Yates: the first `take` draws are distinct; a batch larger than the crop repeats.
    const int slot = k % take;
    const size_t pick = slot + rng_.Below(pixel_pool_.size() - slot);
    std::swap(pixel_pool_[slot], pixel_pool_[pick]);
    const uint32_t p = pixel_pool_[slot];
    add(k, view_index, x0 + p % w, y0 + p / w);
  }
}

}  // namespace nerf
