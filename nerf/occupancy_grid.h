// Occupancy grid for empty-space skipping (Mueller et al. 2022, sec. 5.3 of instant-ngp's NeRF).
//
// A res^3 grid over the sampling box keeps, per cell, an exponential moving average of the field's
// density: every update, each cell's value becomes max(decay * old, density at a random point in the
// cell). A cell is occupied while its density could make a sample of length `step` more than
// `opacity_threshold` opaque. It starts fully occupied. Samples are only taken in occupied cells;
// the grid decides which samples exist, never how a kept sample's value or gradient is computed.
// The density threshold is capped by the grid's mean density (instant-ngp does the same).
#ifndef NERF_OCCUPANCY_GRID_H_
#define NERF_OCCUPANCY_GRID_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "nerf/random.h"

namespace nerf {

struct OccupancyGridConfig {
  int resolution = 128;
  double decay = 0.95;
  double opacity_threshold = 0.01;
  int update_interval = 16;  // training steps between updates
  int warmup_updates = 16;   // the first updates visit every cell; later ones 1 / update_stride
  int update_stride = 8;
  void Check() const;        // throws InputError
};

class OccupancyGrid {
 public:
  // Densities for n points given in [0, 1]^3 box coordinates.
  using DensityFunction = std::function<void(const float* unit_positions, size_t n, float* density)>;

  OccupancyGrid(const OccupancyGridConfig& config, const Eigen::Vector3f& box_min,
                const Eigen::Vector3f& box_max, float step);

  const OccupancyGridConfig& config() const { return config_; }
  // Cell (x, y, z), each in [0, resolution).
  bool OccupiedCell(int x, int y, int z) const {
    const int r = config_.resolution;
    return occupied_[(static_cast<size_t>(z) * r + y) * r + x] != 0;
  }
  // Blocks of macro_size()^3 cells, for skipping large empty regions at once: true if no cell of the
  // block that holds cell (x, y, z) is occupied.
  int macro_size() const { return macro_size_; }
  bool MacroEmpty(int x, int y, int z) const {
    const int m = config_.resolution / macro_size_;
    x /= macro_size_;
    y /= macro_size_;
    z /= macro_size_;
    return macro_occupied_[(static_cast<size_t>(z) * m + y) * m + x] == 0;
  }
  // Updates the cells c with c % stride == phase (all cells for stride 1), the density evaluated in
  // parallel batches by `density`.
  void Update(const DensityFunction& density, uint64_t seed, int stride = 1, int phase = 0);
  double OccupiedFraction() const;
  // Raw state, for checkpoints.
  std::vector<float>& density() { return density_; }
  const std::vector<float>& density() const { return density_; }
  void RefreshOccupancy();

 private:
  OccupancyGridConfig config_;
  Eigen::Vector3f box_min_, box_max_;
  float density_threshold_;
  std::vector<float> density_;
  std::vector<uint8_t> occupied_;
  int macro_size_ = 1;
  std::vector<uint8_t> macro_occupied_;
};

}  // namespace nerf

#endif  // NERF_OCCUPANCY_GRID_H_
