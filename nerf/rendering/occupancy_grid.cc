#include "nerf/rendering/occupancy_grid.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "util/error.h"

namespace nerf {

void OccupancyGridConfig::Check() const { CheckOptionValues(*this); }

OccupancyGrid::OccupancyGrid(const OccupancyGridConfig& config, const Eigen::Vector3f& box_min,
                             const Eigen::Vector3f& box_max, float step)
    : config_((config.Check(), config)), box_min_(box_min), box_max_(box_max) {
  // alpha = 1 - exp(-sigma * step) > threshold  <=>  sigma > -log(1 - threshold) / step.
  density_threshold_ = -std::log1p(-config.opacity_threshold) / step;
  const size_t cells = static_cast<size_t>(config.resolution) * config.resolution * config.resolution;
  density_.assign(cells, std::numeric_limits<float>::max());
  occupied_.assign(cells, 1);
  // Levels 1, 2, ... up to the one with a single block; flags stored from kFirstFlagLevel on.
  block_levels_.resize(1);
  size_t offset = 0;
  for (int k = 1; (1 << (k - 1)) < config.resolution; ++k) {
    const int blocks = (config.resolution + (1 << k) - 1) >> k;
    block_levels_.push_back({blocks, offset});
    if (k >= kFirstFlagLevel) offset += static_cast<size_t>(blocks) * blocks * blocks;
  }
  // 3 bytes of padding: LookupTables' 32-bit gathers may load the last flag.
  block_occupied_.resize(offset + 3);
  for (const BlockLevel& level : block_levels_) {
    level_blocks_.push_back(level.blocks);
    level_offsets_.push_back(static_cast<int>(level.offset));
  }
  bricks_per_side_ = (config.resolution + 3) / 4;
  occupied_bricks_.resize(static_cast<size_t>(bricks_per_side_) * bricks_per_side_ * bricks_per_side_);
  RefreshOccupancy();
}

void OccupancyGrid::SetSampleLengths(const std::function<float(const float* unit_centre)>& length) {
  const int r = config_.resolution;
  cell_thresholds_.resize(density_.size());
  const double min_opacity = -std::log1p(-config_.opacity_threshold);
  for (size_t c = 0; c < density_.size(); ++c) {
    const float centre[3] = {(c % r + 0.5f) / r, ((c / r) % r + 0.5f) / r, (c / (static_cast<size_t>(r) * r) + 0.5f) / r};
    cell_thresholds_[c] = static_cast<float>(min_opacity / length(centre));
  }
  RefreshOccupancy();
}

void OccupancyGrid::Update(const DensityFunction& density, uint64_t seed, int stride, int phase) {
  const int r = config_.resolution;
  const float decay = config_.decay;
  // Visited: the cells of this stride's phase, and each occupied cell that could leave the grid
  // before the stride comes round to it again. Testing those at each update keeps a thin surface's
  // cell occupied although most random points in it miss the surface (docs/EVIDENCE.md). A cell
  // whose density stays above its threshold after `stride` decays without a test stays occupied
  // until its phase whether it is tested or not, since a test only ever raises the value: testing
  // it would change nothing the grid decides before then. A cell never tested (density at float
  // max) is tested.
  const float cap = ThresholdCap(), decays_until_phase = std::pow(decay, stride);
  auto is_visited = [&](size_t c) {
    if (c % stride == static_cast<size_t>(phase)) return true;
    if (!occupied_[c]) return false;
    return density_[c] == std::numeric_limits<float>::max() ||
           density_[c] * decays_until_phase <= CellThreshold(c, cap);
  };
  visited_.clear();
  visited_mask_.assign(density_.size(), 0);
  for (size_t c = 0; c < density_.size(); ++c) {
    if (is_visited(c)) {
      visited_.push_back(static_cast<uint32_t>(c));
      visited_mask_[c] = 1;
    }
  }
  const size_t cells = visited_.size();
  const size_t batch = 1 << 14;
  const size_t n_batches = (cells + batch - 1) / batch;
#pragma omp parallel
  {
    std::vector<float> points(3 * batch), values(batch);
#pragma omp for schedule(dynamic)
    for (size_t b = 0; b < n_batches; ++b) {
      const size_t first = b * batch;
      const size_t count = std::min(batch, cells - first);
      RandomStream rng(seed, b);
      for (size_t k = 0; k < count; ++k) {
        const size_t cell = visited_[first + k];
        const int x = cell % r, y = (cell / r) % r, z = cell / (static_cast<size_t>(r) * r);
        points[3 * k] = (x + rng.Uniform()) / r;
        points[3 * k + 1] = (y + rng.Uniform()) / r;
        points[3 * k + 2] = (z + rng.Uniform()) / r;
      }
      density(points.data(), count, values.data());
      for (size_t k = 0; k < count; ++k) {
        const size_t cell = visited_[first + k];
        const float old = density_[cell] == std::numeric_limits<float>::max() ? 0.0f : density_[cell];
        density_[cell] = std::max(decay * old, values[k]);
      }
    }
    // The cells not visited this time decay too (as in instant-ngp), so that what the field no
    // longer holds leaves the grid at the same pace whatever the stride.
    if (stride > 1) {
#pragma omp for schedule(static)
      for (size_t cell = 0; cell < density_.size(); ++cell) {
        if (!visited_mask_[cell] && density_[cell] != std::numeric_limits<float>::max()) {
          density_[cell] *= decay;
        }
      }
    }
  }
  RefreshOccupancy();
}

void OccupancyGrid::Reset() {
  std::fill(density_.begin(), density_.end(), std::numeric_limits<float>::max());
  RefreshOccupancy();
}

void OccupancyGrid::RefreshOccupancy() {
  // As instant-ngp: the threshold is capped by the mean density, so that an untrained field (whose
  // densities are all small) keeps its denser half instead of emptying the whole grid.
  const float cap = ThresholdCap();
  for (size_t c = 0; c < density_.size(); ++c) occupied_[c] = density_[c] > CellThreshold(c, cap);
  const int r = config_.resolution;
  std::fill(block_occupied_.begin(), block_occupied_.end(), 0);
  std::fill(occupied_bricks_.begin(), occupied_bricks_.end(), 0);
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        if (!occupied_[(static_cast<size_t>(z) * r + y) * r + x]) continue;
        occupied_bricks_[BrickIndex(x, y, z)] |= uint64_t{1} << BrickBit(x, y, z);
        for (int k = kFirstFlagLevel; k < static_cast<int>(block_levels_.size()); ++k) {
          block_occupied_[BlockIndex(k, x, y, z)] = 1;
        }
      }
    }
  }
}

OccupancyGrid OccupancyGrid::Refined(int factor, int points_per_axis, const DensityFunction& density,
                                     uint64_t seed) const {
  OccupancyGridConfig fine_config = config_;
  fine_config.resolution = config_.resolution * factor;
  // The step only sets the density threshold, copied below.
  OccupancyGrid fine(fine_config, box_min_, box_max_, 1.0f);
  fine.density_threshold_ = density_threshold_;
  fine.mean_cap_ = ThresholdCap();
  const int r = config_.resolution, fr = fine_config.resolution;
  auto parent = [&](size_t c) {
    const int x = c % fr, y = (c / fr) % fr, z = c / (static_cast<size_t>(fr) * fr);
    return (static_cast<size_t>(z / factor) * r + y / factor) * r + x / factor;
  };
  if (!cell_thresholds_.empty()) {
    fine.cell_thresholds_.resize(fine.density_.size());
    for (size_t c = 0; c < fine.density_.size(); ++c) fine.cell_thresholds_[c] = cell_thresholds_[parent(c)];
  }
  std::vector<uint32_t> cells;
  for (size_t c = 0; c < fine.density_.size(); ++c) {
    fine.density_[c] = 0.0f;
    if (occupied_[parent(c)]) cells.push_back(static_cast<uint32_t>(c));
  }
  const int points = points_per_axis * points_per_axis * points_per_axis;
  const size_t batch_cells = (1 << 14) / points + 1;
  const size_t n_batches = (cells.size() + batch_cells - 1) / batch_cells;
#pragma omp parallel
  {
    std::vector<float> unit(3 * batch_cells * points), values(batch_cells * points);
#pragma omp for schedule(dynamic)
    for (size_t b = 0; b < n_batches; ++b) {
      const size_t first = b * batch_cells, count = std::min(batch_cells, cells.size() - first);
      RandomStream rng(seed, b);
      size_t n = 0;
      for (size_t k = 0; k < count; ++k) {
        const size_t c = cells[first + k];
        const int x = c % fr, y = (c / fr) % fr, z = c / (static_cast<size_t>(fr) * fr);
        for (int p = 0; p < points; ++p, ++n) {
          // One point in each of the fine cell's points_per_axis^3 sub-cells.
          const int sub[3] = {p % points_per_axis, (p / points_per_axis) % points_per_axis,
                              p / (points_per_axis * points_per_axis)};
          const int corner[3] = {x, y, z};
          for (int axis = 0; axis < 3; ++axis) {
            unit[3 * n + axis] = (corner[axis] + (sub[axis] + rng.Uniform()) / points_per_axis) / fr;
          }
        }
      }
      density(unit.data(), n, values.data());
      for (size_t k = 0; k < count; ++k) {
        const auto cell_values = values.begin() + k * points;
        fine.density_[cells[first + k]] = *std::max_element(cell_values, cell_values + points);
      }
    }
  }
  fine.RefreshOccupancy();
  return fine;
}

std::vector<uint8_t> OccupancyGrid::PackedOccupancy() const {
  std::vector<uint8_t> packed((occupied_.size() + 7) / 8, 0);
  for (size_t c = 0; c < occupied_.size(); ++c) packed[c / 8] |= static_cast<uint8_t>(occupied_[c] << (c % 8));
  return packed;
}

OccupancyGrid OccupancyGrid::FromPackedOccupancy(const OccupancyGridConfig& config, const Eigen::Vector3f& box_min,
                                                 const Eigen::Vector3f& box_max, const std::vector<uint8_t>& packed) {
  OccupancyGrid grid(config, box_min, box_max, 1.0f);
  if (packed.size() != (grid.density_.size() + 7) / 8) {
    throw std::invalid_argument(
        StrCat("packed occupancy of ", packed.size(), " bytes for a grid of ", grid.density_.size(), " cells"));
  }
  // Occupied where the density, 1 or 0, is above 1/2 (the cap above the threshold).
  grid.density_threshold_ = 0.5f;
  grid.mean_cap_ = 1.0f;
  for (size_t c = 0; c < grid.density_.size(); ++c) grid.density_[c] = packed[c / 8] >> (c % 8) & 1;
  grid.RefreshOccupancy();
  return grid;
}

float OccupancyGrid::ThresholdCap() const {
  if (mean_cap_ >= 0) return mean_cap_;
  double sum = 0;
  for (float d : density_) sum += d;
  return static_cast<float>(sum / density_.size());
}

double OccupancyGrid::OccupiedFraction() const {
  size_t n = 0;
  for (uint8_t o : occupied_) n += o;
  return static_cast<double>(n) / occupied_.size();
}

}  // namespace nerf
