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

void RayBatchSampler::NextShuffledRays(int n, std::vector<uint64_t>* codes) {
  if (all_rays_.empty()) {
    size_t total = 0;
    for (int v : train_views_) {
      total += static_cast<size_t>(scene_->views[v].camera.width) * scene_->views[v].camera.height;
    }
    all_rays_.reserve(total);
    for (size_t k = 0; k < train_views_.size(); ++k) {
      const PinholeCamera& camera = scene_->views[train_views_[k]].camera;
      const uint64_t n_pixels = static_cast<uint64_t>(camera.width) * camera.height;
      for (uint64_t p = 0; p < n_pixels; ++p) all_rays_.push_back((static_cast<uint64_t>(k) << 32) | p);
    }
  }
  // Fisher-Yates one draw at a time: position i takes a uniform pick of the rays not yet drawn this
  // epoch. The epoch's order is a uniform permutation, as with a shuffle up front, without the
  // seconds a 64 M-ray shuffle takes before the first step. The picks depend on the positions and
  // the random stream only, so they are drawn first, and the swaps then prefetch the entries they
  // will touch: each is a cache miss in a table of hundreds of MB (lego's is 512 MB).
  const size_t size = all_rays_.size();
  picks_.resize(n);
  size_t i = next_ray_;
  for (int k = 0; k < n; ++k, ++i) {
    if (i >= size) i = 0;
    picks_[k] = i + rng_.Below(size - i);
  }
  codes->resize(n);
  constexpr int kPrefetchAhead = 16;
  for (int k = 0; k < n; ++k) {
    if (k + kPrefetchAhead < n) __builtin_prefetch(&all_rays_[picks_[k + kPrefetchAhead]], 1);
    if (next_ray_ >= size) next_ray_ = 0;
    const size_t position = next_ray_++;
    std::swap(all_rays_[position], all_rays_[picks_[k]]);
    (*codes)[k] = all_rays_[position];
  }
}

void FillRay(const PreparedScene& scene, int slot, uint64_t ray_id, int view_index, int x, int y, RayBatch* batch) {
  const PreparedView& view = scene.views[view_index];
  batch->rays[slot] = CastRay<float>(CameraRay(view.camera, view.world_from_cam, x, y, scene.space));
  for (int c = 0; c < 3; ++c) batch->targets[3 * slot + c] = view.rgb.at(x, y, c);
  const size_t pixel = static_cast<size_t>(y) * view.camera.width + x;
  batch->alphas[slot] = view.alpha.empty() ? 1.0f : view.alpha[pixel];
  batch->ray_ids[slot] = ray_id;
  batch->views[slot] = view_index;
  batch->pixels[2 * slot] = static_cast<float>(x);
  batch->pixels[2 * slot + 1] = static_cast<float>(y);
}

void ResizeRayBatch(int n, RayBatch* batch) {
  batch->rays.resize(n);
  batch->targets.resize(3 * n);
  batch->alphas.resize(n);
  batch->ray_ids.resize(n);
  batch->views.resize(n);
  batch->pixels.resize(2 * n);
}

void RayBatchSampler::Sample(int n, int64_t step, RayBatch* batch) {
  ResizeRayBatch(n, batch);
  auto add = [&](int slot, uint64_t ray_id, int view_index, int x, int y) {
    FillRay(*scene_, slot, ray_id, view_index, x, y, batch);
  };
  if (!options_.no_batching) {
    NextShuffledRays(n, &codes_);
    // The rays and their pixels, each read from a random place in the images: in parallel, so that
    // both cores wait on their cache misses at once.
#pragma omp parallel for schedule(static)
    for (int k = 0; k < n; ++k) {
      const uint64_t code = codes_[k];
      const int view_index = train_views_[code >> 32];
      const int width = scene_->views[view_index].camera.width;
      const uint32_t pixel = static_cast<uint32_t>(code & 0xFFFFFFFFu);
      add(k, next_id_ + k, view_index, pixel % width, pixel / width);
    }
    next_id_ += n;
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
    add(k, next_id_++, view_index, x0 + p % w, y0 + p / w);
  }
}

}  // namespace nerf
