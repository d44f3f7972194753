#include "nerf/cameras/error_map.h"

#include <algorithm>
#include <cmath>

#include "nerf/core/random.h"
#include "util/error.h"

namespace nerf {

void ErrorMapOptions::Check() const {
  CheckInput(mined_fraction >= 0 && mined_fraction < 1, "error map", "mined_fraction must be in [0, 1), not ",
             mined_fraction);
  CheckInput(correction >= 0 && correction <= 1, "error map", "correction must be in [0, 1], not ", correction);
  CheckInput(error_update > 0 && error_update <= 1, "error map", "error_update must be in (0, 1], not ", error_update);
  CheckInput(rebuild_interval >= 1, "error map", "rebuild_interval must be at least 1, not ", rebuild_interval);
}

ErrorMapSampler::ErrorMapSampler(const PreparedScene* scene, const ErrorMapOptions& options)
    : scene_(scene), options_((options.Check(), options)) {
  const std::vector<int> views = options.views.empty() ? scene->ViewsInSplit(Split::kTrain) : options.views;
  CheckInput(!views.empty(), "scene", "has no training views");
  slot_of_view_.assign(scene->views.size(), -1);
  size_t cells = 0;
  for (int v : views) {
    const PreparedView& view = scene->views[v];
    CheckInput(!view.rgb.pixels.empty(), view.name, "training view has no pixels loaded");
    ViewCells c;
    c.view_index = v;
    c.cells_x = (view.camera.width + kCellPixels - 1) / kCellPixels;
    c.cells_y = (view.camera.height + kCellPixels - 1) / kCellPixels;
    c.first_cell = cells;
    cells += static_cast<size_t>(c.cells_x) * c.cells_y;
    slot_of_view_[v] = static_cast<int>(views_.size());
    views_.push_back(c);
  }
  area_.resize(cells);
  cell_view_.resize(cells);
  for (size_t slot = 0; slot < views_.size(); ++slot) {
    const ViewCells& c = views_[slot];
    const PinholeCamera& camera = scene->views[c.view_index].camera;
    for (int cy = 0; cy < c.cells_y; ++cy) {
      for (int cx = 0; cx < c.cells_x; ++cx) {
        const size_t cell = c.first_cell + static_cast<size_t>(cy) * c.cells_x + cx;
        area_[cell] = static_cast<float>(std::min(kCellPixels, camera.width - cx * kCellPixels) *
                                         std::min(kCellPixels, camera.height - cy * kCellPixels));
        cell_view_[cell] = static_cast<int>(slot);
        pixels_ += area_[cell];
      }
    }
  }
  error_.assign(cells, 1.0f);
  Rebuild();
  batches_since_rebuild_ = options_.rebuild_interval;  // the first batch sees the records made before it
}

size_t ErrorMapSampler::CellOf(int view_index, int x, int y) const {
  const ViewCells& c = views_[slot_of_view_[view_index]];
  return c.first_cell + static_cast<size_t>(y / kCellPixels) * c.cells_x + x / kCellPixels;
}

void ErrorMapSampler::Rebuild() {
  double total_error = 0;
  for (float e : error_) total_error += e;
  const double mined = total_error > 0 ? options_.mined_fraction : 0.0;
  cumulative_.resize(error_.size() + 1);
  cumulative_[0] = 0;
  for (size_t c = 0; c < error_.size(); ++c) {
    const double p = (1 - mined) * area_[c] / pixels_ + (mined > 0 ? mined * error_[c] / total_error : 0.0);
    cumulative_[c + 1] = cumulative_[c] + p;
  }
  batches_since_rebuild_ = 0;
}

void ErrorMapSampler::Sample(int n, RayBatch* batch, std::vector<float>* loss_weights) {
  if (batches_since_rebuild_ >= options_.rebuild_interval) Rebuild();
  ++batches_since_rebuild_;
  ResizeRayBatch(n, batch);
  loss_weights->resize(n);
  const double total = cumulative_.back();
  double weight_sum = 0;
  // Each ray's cell and pixel from its own random stream, so the batch does not depend on the threads.
#pragma omp parallel for schedule(static) reduction(+ : weight_sum)
  for (int k = 0; k < n; ++k) {
    const uint64_t ray_id = next_id_ + k;
    RandomStream random(options_.seed ^ 0xE5A0C3F1D2B49687ull, ray_id);
    const double u = random.Uniform() * total;
    const size_t cell = std::min<size_t>(
        area_.size() - 1, std::upper_bound(cumulative_.begin() + 1, cumulative_.end(), u) - (cumulative_.begin() + 1));
    const ViewCells& c = views_[cell_view_[cell]];
    const PinholeCamera& camera = scene_->views[c.view_index].camera;
    const size_t local = cell - c.first_cell;
    const int x0 = static_cast<int>(local % c.cells_x) * kCellPixels,
              y0 = static_cast<int>(local / c.cells_x) * kCellPixels;
    const int w = std::min(kCellPixels, camera.width - x0), h = std::min(kCellPixels, camera.height - y0);
    const int pixel = static_cast<int>(random.Below(static_cast<uint64_t>(w) * h));
    FillRay(*scene_, k, ray_id, c.view_index, x0 + pixel % w, y0 + pixel / w, batch);
    // p_uniform / p for this pixel: (1 / pixels) / (p(cell) / area(cell)).
    const double p_cell = (cumulative_[cell + 1] - cumulative_[cell]) / total;
    const double weight = std::pow(area_[cell] / (pixels_ * p_cell), options_.correction);
    (*loss_weights)[k] = static_cast<float>(weight);
    weight_sum += weight;
  }
  next_id_ += n;
  const float scale = n > 0 ? static_cast<float>(n / weight_sum) : 1.0f;
  for (float& w : *loss_weights) w *= scale;
}

void ErrorMapSampler::Record(const RayBatch& batch, const float* squared_errors, int n) {
  const float a = static_cast<float>(options_.error_update);
  for (int k = 0; k < n; ++k) {
    const size_t cell =
        CellOf(batch.views[k], static_cast<int>(batch.pixels[2 * k]), static_cast<int>(batch.pixels[2 * k + 1]));
    // RMS over the channels: the size of the ray's gradient, what importance sampling should follow.
    if (!std::isfinite(squared_errors[k])) continue;  // a failed step's
    const float residual = std::sqrt(std::max(0.0f, squared_errors[k]) / 3.0f);
    error_[cell] += a * (residual - error_[cell]);
  }
}

double ErrorMapSampler::PixelProbability(int view_index, int x, int y) const {
  const size_t cell = CellOf(view_index, x, y);
  return (cumulative_[cell + 1] - cumulative_[cell]) / cumulative_.back() / area_[cell];
}

float ErrorMapSampler::CellError(int view_index, int x, int y) const { return error_[CellOf(view_index, x, y)]; }

}  // namespace nerf
