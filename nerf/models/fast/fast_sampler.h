// The fast model's sampler, one of its parts (nerf/models/fast/fast_model.h): the sampling box of
// the scene's ray space (MakeSamplingBox), the occupancy grid over it with its updates, the
// marching of a step's rays, each on its lattice (jittered per ray) through the occupied cells,
// and the cut of the samples behind each ray's opaque point. The densities it updates and cuts
// from are the field's, handed in.
#ifndef NERF_MODELS_FAST_FAST_SAMPLER_H_
#define NERF_MODELS_FAST_FAST_SAMPLER_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "nerf/cameras/ray_batch.h"
#include "nerf/core/checkpoint.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/fast/fast_model_config.h"
#include "nerf/rendering/occupancy_grid.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {

class FastSampler {
 public:
  FastSampler(const FastModelConfig& config, const PreparedScene& scene);

  const SamplingBox& box() const { return box_; }
  const OccupancyGrid& occupancy() const { return occupancy_; }
  // The grid's densities, for checkpoints (RefreshOccupancy after writing them).
  OccupancyGrid& occupancy() { return occupancy_; }

  // Marches rays [0, n_rays) of the batch (ray r's lattice shifted by jitter[r] of a step) and
  // writes their samples to *samples: counts, offsets, t, deltas, positions and directions. Rays
  // are kept, in order, until they hold max_samples (the rest are left out: the first steps, while
  // the grid is still fully occupied, would march ten times a step's samples); the ray fields of
  // *samples (targets, backgrounds, ray_weights) are cut to the rays kept. Returns their count.
  int March(const RayBatch& batch, const std::vector<float>& jitter, int n_rays, size_t max_samples,
            FastSamples* samples);
  // The distortion loss's per-sample distances of *samples (marched from these rays), in units of
  // the scene's depth range, and its kernel width; with weight 0 the term is off and no distances
  // are written.
  void SetDistortionTerm(const RayBatch& batch, const std::vector<float>& jitter, double weight,
                         FastSamples* samples) const;
  // The occlusion cut: drops, per ray, the samples behind the point where less than
  // min_transmittance of its light is left (as rendering stops there). The densities that decide it
  // are evaluated in waves along the rays (CutOccludedSamples, the first of kFirstWaveSamples per
  // ray), so most samples behind a surface are never encoded: `evaluate` gives a wave's n samples
  // (indices into *samples) their features (dims each, in that order) and densities. On return
  // *samples holds the kept samples and *features their features, in the same order. Returns the
  // samples kept.
  using WaveEvaluator = std::function<void(const uint32_t* wave, size_t n, float* features, float* densities)>;
  size_t CutOccluded(float min_transmittance, int dims, const WaveEvaluator& evaluate, FastSamples* samples,
                     std::vector<float>* features);
  // Samples whose density the last cut evaluated.
  size_t last_evaluated() const { return last_evaluated_; }
  // An update of the grid from the field's densities (every cell during the warm-up updates, then
  // 1 / update_stride of them in turn); `seed` draws the points.
  void UpdateOccupancy(const OccupancyGrid::DensityFunction& density, uint64_t seed);
  // Every cell occupied again and the warm-up from the start, as for a new field.
  void Reset();
  // Checkpoint: the grid's densities, "sampler.occupancy_density" (a resolution^3 tensor).
  // LoadState throws InputError when the value is missing or of another resolution.
  void SaveState(Checkpoint* checkpoint) const;
  void LoadState(const Checkpoint& checkpoint);

 private:
  OccupancyGridConfig occupancy_config_;
  int max_samples_per_ray_;
  SamplingBox box_;
  OccupancyGrid occupancy_;
  int occupancy_updates_ = 0;
  float distortion_scale_;  // ray-space distance -> units of the scene's depth range
  // Per ray, for counting its samples with MarchSegments: its lattice (empty where the ray misses
  // the box), the lattice index reached, its slot (the ray's own index).
  std::vector<RayLattice> lattices_;
  std::vector<int> march_indices_, march_slots_;
  // The first wave of CutOccludedSamples: lego's lit rays keep a few samples each.
  static constexpr int kFirstWaveSamples = 8;
  size_t last_evaluated_ = 0;
  // The cut's spares to gather the kept samples into, swapped in after.
  std::vector<float> spare_t_, spare_deltas_, spare_positions_, spare_directions_, spare_features_;
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_FAST_SAMPLER_H_
