// The fast model's rendering grid, one of its parts (nerf/models/fast/fast_model.h): an occupancy
// grid render_occupancy_factor times finer than the training one, baked from the trained field
// (OccupancyGrid::Refined), which evaluations and videos march instead of the training grid. It is
// baked once, on request, kept until the field changes, and travels in the checkpoint's render
// cache so that a trained model is baked once. Safe to call from several threads.
#ifndef NERF_MODELS_FAST_BAKED_RENDER_GRID_H_
#define NERF_MODELS_FAST_BAKED_RENDER_GRID_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "nerf/rendering/occupancy_grid.h"

namespace nerf {

struct BakedRenderGridOptions {
  int factor = 2;           // FastModelConfig::render_occupancy_factor; 1: no bake
  int points_per_axis = 2;  // render_occupancy_points
  double max_points = 1e8;  // render_occupancy_max_points
  uint64_t seed = 1;        // of the stratified points
};

class BakedRenderGrid {
 public:
  explicit BakedRenderGrid(const BakedRenderGridOptions& options) : options_(options) {}

  // Points a bake from `training` evaluates; 0 when baking is off or it would take over max_points.
  double PointsToBake(const OccupancyGrid& training) const;
  // Bakes from `training` with the field's `density` unless a grid is baked, baking is off, or over
  // its budget; true when it baked one now.
  bool Bake(const OccupancyGrid& training, const OccupancyGrid::DensityFunction& density);
  // The grid rendering marches: the baked one, else `training`.
  const OccupancyGrid& GridOr(const OccupancyGrid& training) const;
  bool baked() const;
  // The field or the training grid changed: the baked grid no longer holds.
  void Drop();

  // The render cache of a checkpoint: i32 factor, i32 points_per_axis, then the baked grid's
  // OccupancyGrid::PackedOccupancy bytes; empty when none is baked.
  std::string Pack() const;
  // Restores a grid from Pack's bytes where it was baked with these options' factor and points
  // (else none: baked again when asked); the training grid's resolution and box decide the baked
  // one's. Throws InputError on a cache that does not fit them.
  void Unpack(const std::string& cache, const OccupancyGrid& training, const Eigen::Vector3f& box_min,
              const Eigen::Vector3f& box_max);

 private:
  BakedRenderGridOptions options_;
  mutable std::mutex mutex_;
  std::unique_ptr<OccupancyGrid> grid_;  // null: none since the last change
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_BAKED_RENDER_GRID_H_
