#include "nerf/models/fast/baked_render_grid.h"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "util/error.h"

namespace nerf {

namespace {

constexpr size_t kHeader = 2 * sizeof(int32_t);  // factor, points_per_axis

}  // namespace

double BakedRenderGrid::PointsToBake(const OccupancyGrid& training) const {
  if (options_.factor <= 1) return 0;
  const double cells = training.OccupiedFraction() * std::pow(training.config().resolution, 3);
  const double points = cells * std::pow(options_.factor * options_.points_per_axis, 3);
  return points <= options_.max_points ? points : 0;
}

bool BakedRenderGrid::Bake(const OccupancyGrid& training, const OccupancyGrid::DensityFunction& density) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (grid_ || PointsToBake(training) == 0) return false;
  grid_ = std::make_unique<OccupancyGrid>(
      training.Refined(options_.factor, options_.points_per_axis, density, options_.seed));
  return true;
}

const OccupancyGrid& BakedRenderGrid::GridOr(const OccupancyGrid& training) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return grid_ ? *grid_ : training;
}

bool BakedRenderGrid::baked() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return grid_ != nullptr;
}

void BakedRenderGrid::Drop() {
  std::lock_guard<std::mutex> lock(mutex_);
  grid_.reset();
}

std::string BakedRenderGrid::Pack() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!grid_) return std::string();
  const int32_t header[2] = {options_.factor, options_.points_per_axis};
  const std::vector<uint8_t> packed = grid_->PackedOccupancy();
  std::string cache(reinterpret_cast<const char*>(header), kHeader);
  cache.append(packed.begin(), packed.end());
  return cache;
}

void BakedRenderGrid::Unpack(const std::string& cache, const OccupancyGrid& training, const Eigen::Vector3f& box_min,
                             const Eigen::Vector3f& box_max) {
  Drop();
  if (cache.empty()) return;
  CheckInput(cache.size() >= kHeader, "checkpoint", "render cache of ", cache.size(), " bytes is truncated");
  int32_t header[2];
  std::memcpy(header, cache.data(), kHeader);
  // Baked with another refinement than these options': left out, baked again when asked.
  if (header[0] != options_.factor || header[1] != options_.points_per_axis) return;
  OccupancyGridConfig fine = training.config();
  fine.resolution *= options_.factor;
  const std::vector<uint8_t> packed(cache.begin() + kHeader, cache.end());
  try {
    auto grid = std::make_unique<OccupancyGrid>(OccupancyGrid::FromPackedOccupancy(fine, box_min, box_max, packed));
    std::lock_guard<std::mutex> lock(mutex_);
    grid_ = std::move(grid);
  } catch (const std::invalid_argument& e) {
    throw InputError(StrCat("checkpoint: baked rendering grid does not fit the occupancy grid (", e.what(), ")"));
  }
}

}  // namespace nerf
