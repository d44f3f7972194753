#include "nerf/models/fast/occluded_samples.h"

#include <algorithm>

#include "nerf/rendering/volume_rendering.h"

namespace nerf {

OccludedSampleCut CutOccludedSamples(const std::vector<int>& counts, const std::vector<size_t>& offsets,
                                     const float* deltas, float min_transmittance, int first_wave,
                                     const WaveDensities& densities) {
  const int n_rays = static_cast<int>(counts.size());
  OccludedSampleCut cut;
  cut.visible.assign(n_rays, 0);
  cut.slot.resize(n_rays > 0 ? offsets[n_rays - 1] + counts[n_rays - 1] : 0);
  std::vector<float> transmittance(n_rays, 1.0f);
  std::vector<int> open;  // rays with samples left to evaluate; visible[r] of them evaluated so far
  for (int r = 0; r < n_rays; ++r) {
    if (counts[r] > 0) open.push_back(r);
  }
  std::vector<size_t> wave_first;  // per open ray: its first sample's place in the wave
  std::vector<uint32_t> wave;
  std::vector<float> wave_densities;
  for (int wave_size = std::max(1, first_wave); !open.empty(); wave_size *= 2) {
    wave_first.resize(open.size() + 1);
    wave_first[0] = 0;
    for (size_t k = 0; k < open.size(); ++k) {
      const int r = open[k];
      wave_first[k + 1] = wave_first[k] + std::min(wave_size, counts[r] - cut.visible[r]);
    }
    wave.resize(wave_first.back());
    wave_densities.resize(wave.size());
    const int n_open = static_cast<int>(open.size());
#pragma omp parallel for schedule(dynamic, 256)
    for (int k = 0; k < n_open; ++k) {
      const int r = open[k];
      for (size_t j = wave_first[k]; j < wave_first[k + 1]; ++j) {
        const size_t sample = offsets[r] + cut.visible[r] + (j - wave_first[k]);
        wave[j] = static_cast<uint32_t>(sample);
        cut.slot[sample] = static_cast<uint32_t>(cut.evaluated + j);
      }
    }
    densities(wave.data(), wave.size(), wave_densities.data());
    // Each open ray walks its part of the wave; it closes where its transmittance falls below the
    // minimum (that sample included, as rendering composites it) or at its last sample.
    std::vector<char> closed(n_open, 0);
#pragma omp parallel for schedule(dynamic, 256)
    for (int k = 0; k < n_open; ++k) {
      const int r = open[k];
      float t = transmittance[r];
      int n = cut.visible[r];
      for (size_t j = wave_first[k]; j < wave_first[k + 1] && t >= min_transmittance; ++j, ++n) {
        t = CompositeSample(t, wave_densities[j], deltas[wave[j]]).transmittance;
      }
      transmittance[r] = t;
      cut.visible[r] = n;
      closed[k] = t < min_transmittance || n == counts[r];
    }
    cut.evaluated += wave.size();
    size_t kept = 0;
    for (int k = 0; k < n_open; ++k) {
      if (!closed[k]) open[kept++] = open[k];
    }
    open.resize(kept);
  }
  return cut;
}

}  // namespace nerf
