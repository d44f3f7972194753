// Occupancy grid for empty-space skipping (Mueller et al. 2022, sec. 5.3 of instant-ngp's NeRF).
//
// A res^3 grid over the sampling box keeps, per cell, an exponential moving average of the field's
// density: every update, each cell's value decays (times `decay`), and the cells visited by that
// update (all; or 1 / update_stride of them, and the occupied cells that could otherwise leave the
// grid before the stride comes round to them) take the max with the density at a random point in
// the cell. A cell is occupied while its density could make a sample of length
// `step` more than `opacity_threshold` opaque. It starts fully occupied. Samples are only taken in
// occupied cells; the grid decides which samples exist, never how a kept sample's value or gradient
// is computed. The density threshold is capped by the grid's mean density (instant-ngp does the same).
#ifndef NERF_RENDERING_OCCUPANCY_GRID_H_
#define NERF_RENDERING_OCCUPANCY_GRID_H_

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <functional>
#include <vector>

#include "nerf/core/options.h"
#include "nerf/core/random.h"

namespace nerf {

struct OccupancyGridConfig {
  int resolution = 128;
  double decay = 0.95;
  double opacity_threshold = 0.01;
  int update_interval = 16;  // training steps between updates
  int warmup_updates = 16;   // the first updates visit every cell; later ones 1 / update_stride
  int update_stride = 8;
  void Check() const;        // throws InputError naming the option
};

// Keys, ranges and help (nerf/core/options.h).
template <typename V>
void VisitOptions(V& v, OccupancyGridConfig* c) {
  v.Number("resolution", &c->resolution, 1, 512, "cells per side of the occupancy grid");
  v.Number("decay", &c->decay, 1e-3, 1, "each update keeps max(decay * old, new) density per cell");
  v.Number("opacity_threshold", &c->opacity_threshold, 1e-6, 0.999,
           "a cell is occupied while one marching step through it would be at least this opaque");
  v.Number("update_interval", &c->update_interval, 1, 1e6, "training steps between updates");
  v.Number("warmup_updates", &c->warmup_updates, 0, 1e6, "first updates, which visit every cell");
  v.Number("update_stride", &c->update_stride, 1, 1024, "later updates visit 1 / update_stride of the cells");
}

class OccupancyGrid {
 public:
  // Densities for n points given in [0, 1]^3 box coordinates.
  using DensityFunction = std::function<void(const float* unit_positions, size_t n, float* density)>;

  OccupancyGrid(const OccupancyGridConfig& config, const Eigen::Vector3f& box_min,
                const Eigen::Vector3f& box_max, float step);

  const OccupancyGridConfig& config() const { return config_; }
  // Cell (x, y, z), each in [0, resolution).
  bool OccupiedCell(int x, int y, int z) const {
    return (occupied_bricks_[BrickIndex(x, y, z)] >> BrickBit(x, y, z) & 1) != 0;
  }
  // Side, in cells, of the largest empty block holding cell (x, y, z) among the aligned blocks of
  // 2^k cells per side (k >= 0); 0 if the cell itself is occupied. Marching jumps over such a block
  // at once, so a ray through empty space costs a few lookups per large block, not one per cell.
  // Levels 0-2 are read from the cell's brick (one word: the marching's most frequent lookups,
  // which would otherwise miss the cache in three large arrays), the coarser ones from
  // block_occupied_.
  int EmptyBlockSize(int x, int y, int z) const {
    const uint64_t brick = occupied_bricks_[BrickIndex(x, y, z)];
    const int bit = BrickBit(x, y, z);
    if (brick >> bit & 1) return 0;
    // The cell's 2^3 block in its brick: the bits of (0 or 1, 0 or 1, 0 or 1), moved to its corner.
    constexpr uint64_t kBlockOfTwo = 0x330033;
    if (brick & (kBlockOfTwo << (bit & 0b101010))) return 1;
    if (brick != 0) return 2;
    const int levels = static_cast<int>(block_levels_.size());
    int k = kFirstFlagLevel;
    for (; k < levels; ++k) {
      if (block_occupied_[BlockIndex(k, x, y, z)]) break;
    }
    return 1 << (std::min(k, levels) - 1);
  }
  // The tables behind EmptyBlockSize, for the vectorised marcher (ray_marching_batch.cc), which
  // answers the same question 16 cells at a time. block_occupied has 3 readable bytes past its end, so
  // a 32-bit gather may load the last flag.
  struct LookupTables {
    int resolution;
    const uint64_t* bricks;
    int bricks_per_side;
    const uint8_t* block_occupied;
    int levels;            // block levels; flags for k in [first_flag_level, levels)
    int first_flag_level;
    const int* level_blocks;      // blocks per side of level k
    const int* level_offsets;     // where level k's flags start in block_occupied
  };
  LookupTables lookup_tables() const {
    return {config_.resolution,        occupied_bricks_.data(),    bricks_per_side_,
            block_occupied_.data(),    static_cast<int>(block_levels_.size()), kFirstFlagLevel,
            level_blocks_.data(),      level_offsets_.data()};
  }
  // Where samples stand for different lengths in different cells (a contracted space: far cells'
  // samples stand for long stretches of world), the length of a sample in each cell, given at the
  // cell's centre in [0, 1]^3 box coordinates; the occupancy threshold of a cell is then the density
  // that makes such a sample opacity_threshold opaque. Default: `step` everywhere.
  void SetSampleLengths(const std::function<float(const float* unit_centre)>& length);
  // Updates the cells c with c % stride == phase (all cells for stride 1) and the occupied cells
  // that stride decays would take to their threshold, the density evaluated in parallel batches by
  // `density`; every other cell decays.
  void Update(const DensityFunction& density, uint64_t seed, int stride = 1, int phase = 0);
  // A grid `factor` times finer over the same box, for rendering a trained field: a fine cell inside
  // an occupied cell of this grid takes the largest density at points_per_axis^3 stratified random
  // points in it; the others are empty. The thresholds are this grid's (a contracted space's per
  // cell: the parent cell's), capped by this grid's mean density.
  OccupancyGrid Refined(int factor, int points_per_axis, const DensityFunction& density, uint64_t seed) const;
  double OccupiedFraction() const;
  // The occupied cells, one bit each (cell c in byte c / 8, bit c % 8): all that marching reads of a
  // grid, for storing a baked one.
  std::vector<uint8_t> PackedOccupancy() const;
  // A grid over the box whose occupied cells are `packed`'s (PackedOccupancy of a grid with this
  // config), for marching only: its densities are 1 in occupied cells and 0 elsewhere. Throws
  // std::invalid_argument where packed's size does not fit the resolution.
  static OccupancyGrid FromPackedOccupancy(const OccupancyGridConfig& config, const Eigen::Vector3f& box_min,
                                           const Eigen::Vector3f& box_max, const std::vector<uint8_t>& packed);
  // Raw state, for checkpoints.
  std::vector<float>& density() { return density_; }
  const std::vector<float>& density() const { return density_; }
  void RefreshOccupancy();
  // Every cell occupied again, as a new grid (its sample lengths kept).
  void Reset();

 private:
  OccupancyGridConfig config_;
  Eigen::Vector3f box_min_, box_max_;
  float density_threshold_;
  std::vector<float> cell_thresholds_;  // per cell when SetSampleLengths was called
  std::vector<float> density_;
  std::vector<uint8_t> occupied_;
  float mean_cap_ = -1;  // Refined: the coarse grid's mean density caps the thresholds; -1: this grid's
  // What caps the density thresholds: mean_cap_, or this grid's mean density.
  float ThresholdCap() const;
  // The density above which cell c is occupied, given ThresholdCap().
  float CellThreshold(size_t c, float cap) const {
    return std::min(cell_thresholds_.empty() ? density_threshold_ : cell_thresholds_[c], cap);
  }
  // Level k (k >= 1) of the block hierarchy: ceil(resolution / 2^k)^3 blocks. Levels 0-2 (the
  // cells, 2^3 and 4^3 blocks) are answered by occupied_bricks_; from kFirstFlagLevel on, flags
  // "some cell of the block is occupied" at block_occupied_[offset...].
  static constexpr int kFirstFlagLevel = 3;
  struct BlockLevel {
    int blocks = 0;
    size_t offset = 0;
  };
  std::vector<BlockLevel> block_levels_;
  // Where the level-k block holding cell (x, y, z) sits in block_occupied_.
  size_t BlockIndex(int k, int x, int y, int z) const {
    const BlockLevel& level = block_levels_[k];
    return level.offset + (static_cast<size_t>(z >> k) * level.blocks + (y >> k)) * level.blocks + (x >> k);
  }
  std::vector<uint8_t> block_occupied_;
  std::vector<int> level_blocks_, level_offsets_;  // block_levels_ as 32-bit arrays (LookupTables)
  // The occupied cells again, one bit each, in bricks of 4^3 cells: bit (z % 4) 16 + (y % 4) 4 +
  // x % 4 of word BrickIndex (cells beyond the resolution: 0). A brick is a level-2 block and its
  // eight 2^3 blocks are level 1's, so one word answers levels 0-2 (EmptyBlockSize).
  std::vector<uint64_t> occupied_bricks_;
  int bricks_per_side_ = 0;
  size_t BrickIndex(int x, int y, int z) const {
    return (static_cast<size_t>(z >> 2) * bricks_per_side_ + (y >> 2)) * bricks_per_side_ + (x >> 2);
  }
  static int BrickBit(int x, int y, int z) { return (z & 3) << 4 | (y & 3) << 2 | (x & 3); }
  // Cells of the current update, listed and flagged (kept to reuse their storage).
  std::vector<uint32_t> visited_;
  std::vector<uint8_t> visited_mask_;
};

}  // namespace nerf

#endif  // NERF_RENDERING_OCCUPANCY_GRID_H_
