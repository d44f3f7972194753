// Which of a training step's marched samples are kept: per ray, those up to the one after which
// less than min_transmittance of its light is left, exactly the samples rendering composites.
//
// A sample's density costs its hash encoding and the density MLP, and most marched samples lie
// behind a surface (lego: three in four once the field is sharp). So the densities are asked for in
// waves along the rays: the first `first_wave` samples of every ray, then twice as many of each ray
// still open, and so on. A ray closes at its cut or its last sample; only the rest of the wave its
// cut falls in is evaluated behind it.
#ifndef NERF_MODELS_FAST_OCCLUDED_SAMPLES_H_
#define NERF_MODELS_FAST_OCCLUDED_SAMPLES_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace nerf {

// Evaluates the densities of the n samples samples[0..n) (indices into the step's samples, ray by
// ray) into densities[0..n). Called once per wave.
using WaveDensities = std::function<void(const uint32_t* samples, size_t n, float* densities)>;

struct OccludedSampleCut {
  std::vector<int> visible;    // per ray: its samples kept, from its first
  std::vector<uint32_t> slot;  // per sample: its place in evaluation order (only evaluated samples)
  size_t evaluated = 0;        // samples whose density was evaluated
};

// Ray r owns samples offsets[r] .. offsets[r] + counts[r] - 1, of lengths deltas (alpha = 1 -
// exp(-sigma delta)). The result is the same as evaluating every sample and walking each ray.
OccludedSampleCut CutOccludedSamples(const std::vector<int>& counts, const std::vector<size_t>& offsets,
                                     const float* deltas, float min_transmittance, int first_wave,
                                     const WaveDensities& densities);

}  // namespace nerf

#endif  // NERF_MODELS_FAST_OCCLUDED_SAMPLES_H_
