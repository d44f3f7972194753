#include "nerf/models/fast/fast_sampler.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "nerf/models/fast/occluded_samples.h"

namespace nerf {

FastSampler::FastSampler(const FastModelConfig& config, const PreparedScene& scene)
    : occupancy_config_(config.occupancy),
      max_samples_per_ray_(config.max_samples_per_ray),
      box_(MakeSamplingBox(scene, config)),
      occupancy_(config.occupancy, box_.min, box_.max, box_.step),
      // The sampling box's step is 1 / marching_steps of its diagonal, 1 / ndc_depth_steps of NDC's
      // depth range.
      distortion_scale_(1.0f / (box_.step * (scene.space.ndc ? config.ndc_depth_steps : config.marching_steps))) {
  if (box_.contracted) {
    // A sample at contracted radius rho > 1 (world radius r = 1 / (2 - rho)) stands for the world
    // length step r^2 / outer_range on a ray leaving the unit cube radially (du/ds of the lattice).
    const float step = box_.step, outer_range = box_.outer_range;
    occupancy_.SetSampleLengths([step, outer_range](const float* unit) {
      float rho = 0;
      for (int k = 0; k < 3; ++k) rho = std::max(rho, std::abs(4.0f * unit[k] - 2.0f));
      if (rho <= 1.0f) return step;
      const float r = 1.0f / (2.0f - rho);
      return step * r * r / outer_range;
    });
  }
}

int FastSampler::March(const RayBatch& batch, const std::vector<float>& jitter, int n_rays, size_t max_samples,
                       FastSamples* samples) {
  FastSamples& s = *samples;
  s.counts.resize(n_rays);
  // The counts: MarchRay's, in chunks of rays marched side by side (MarchSegments).
  lattices_.resize(n_rays);
  march_indices_.assign(n_rays, 0);
  march_slots_.resize(n_rays);
  constexpr int kChunk = 256;
#pragma omp parallel for schedule(dynamic, 1)
  for (int begin = 0; begin < n_rays; begin += kChunk) {
    const int end = std::min(n_rays, begin + kChunk);
    for (int r = begin; r < end; ++r) {
      if (!MakeRayLattice(batch.rays[r], box_, jitter[r], &lattices_[r])) lattices_[r] = RayLattice();  // no points
      march_slots_[r] = r;
    }
    MarchSegments(batch.rays.data(), lattices_.data(), &march_slots_[begin], end - begin, march_indices_.data(), box_,
                  occupancy_, max_samples_per_ray_, nullptr, &s.counts[begin]);
  }
  size_t kept_samples = 0;
  int kept_rays = 0;
  while (kept_rays < n_rays && kept_samples < max_samples) kept_samples += s.counts[kept_rays++];
  n_rays = kept_rays;
  s.counts.resize(n_rays);
  s.targets.resize(3 * n_rays);
  if (!s.backgrounds.empty()) s.backgrounds.resize(3 * n_rays);
  if (!s.ray_weights.empty()) s.ray_weights.resize(n_rays);
  s.offsets.resize(n_rays + 1);
  s.offsets[0] = 0;
  for (int r = 0; r < n_rays; ++r) s.offsets[r + 1] = s.offsets[r] + s.counts[r];
  const size_t total = s.offsets[n_rays];
  s.t.resize(total);
  s.deltas.resize(total);
  s.positions.resize(3 * total);
  s.directions.resize(3 * total);
#pragma omp parallel for schedule(dynamic, 64)
  for (int r = 0; r < n_rays; ++r) {
    const Ray<float>& ray = batch.rays[r];
    float* t = s.t.data() + s.offsets[r];
    MarchRay(ray, jitter[r], box_, occupancy_, max_samples_per_ray_, t, s.deltas.data() + s.offsets[r]);
    for (int k = 0; k < s.counts[r]; ++k) {
      const size_t i = s.offsets[r] + k;
      SamplePosition(ray, t[k], box_, &s.positions[3 * i]);
      for (int c = 0; c < 3; ++c) s.directions[3 * i + c] = ray.viewdir[c];
    }
  }
  return n_rays;
}

void FastSampler::SetDistortionTerm(const RayBatch& batch, const std::vector<float>& jitter, double weight,
                                    FastSamples* samples) const {
  FastSamples& s = *samples;
  s.distortion_weight = weight;
  s.distortion_width = box_.step * distortion_scale_;
  if (weight == 0) {
    s.distortion_distance.clear();
    return;
  }
  s.distortion_distance.resize(s.n_samples());
#pragma omp parallel for schedule(dynamic, 256)
  for (int r = 0; r < s.n_rays(); ++r) {
    if (s.counts[r] == 0) continue;
    RayLattice lattice;
    MakeRayLattice(batch.rays[r], box_, jitter[r], &lattice);
    for (size_t i = s.offsets[r]; i < s.offsets[r + 1]; ++i) {
      s.distortion_distance[i] = lattice.LatticeDistance(s.t[i]) * distortion_scale_;
    }
  }
}

size_t FastSampler::CutOccluded(float min_transmittance, int dims, const WaveEvaluator& evaluate, FastSamples* samples,
                                std::vector<float>* features) {
  FastSamples& s = *samples;
  const int n_rays = s.n_rays();
  features->resize(static_cast<size_t>(dims) * s.n_samples());  // in the order evaluated
  size_t evaluated = 0;
  auto wave_densities = [&](const uint32_t* wave, size_t n, float* densities) {
    evaluate(wave, n, features->data() + dims * evaluated, densities);
    evaluated += n;
  };
  const OccludedSampleCut cut =
      CutOccludedSamples(s.counts, s.offsets, s.deltas.data(), min_transmittance, kFirstWaveSamples, wave_densities);
  last_evaluated_ = cut.evaluated;
  std::vector<size_t> visible_offsets(n_rays + 1, 0);
  for (int r = 0; r < n_rays; ++r) visible_offsets[r + 1] = visible_offsets[r] + cut.visible[r];
  const size_t kept = visible_offsets[n_rays];
  // Gather the visible samples, ray by ray, into the spare buffers, then swap them in.
  spare_t_.resize(kept);
  spare_deltas_.resize(kept);
  spare_positions_.resize(3 * kept);
  spare_directions_.resize(3 * kept);
  spare_features_.resize(static_cast<size_t>(dims) * kept);
  const float* all_features = features->data();
#pragma omp parallel for schedule(dynamic, 256)
  for (int r = 0; r < n_rays; ++r) {
    const size_t from = s.offsets[r], to = visible_offsets[r], n = cut.visible[r];
    if (n == 0) continue;  // &v[i] of an empty buffer (no visible sample at all) is undefined
    std::copy_n(&s.t[from], n, &spare_t_[to]);
    std::copy_n(&s.deltas[from], n, &spare_deltas_[to]);
    std::copy_n(&s.positions[3 * from], 3 * n, &spare_positions_[3 * to]);
    std::copy_n(&s.directions[3 * from], 3 * n, &spare_directions_[3 * to]);
    // A ray's samples have consecutive slots within each wave: copied a wave's run at a time.
    for (size_t k = 0, run; k < n; k += run) {
      const size_t slot = cut.slot[from + k];
      for (run = 1; k + run < n && cut.slot[from + k + run] == slot + run;) ++run;
      std::copy_n(all_features + dims * slot, dims * run, &spare_features_[dims * (to + k)]);
    }
  }
  s.t.swap(spare_t_);
  s.deltas.swap(spare_deltas_);
  s.positions.swap(spare_positions_);
  s.directions.swap(spare_directions_);
  features->swap(spare_features_);
  s.counts.assign(cut.visible.begin(), cut.visible.end());
  s.offsets.assign(visible_offsets.begin(), visible_offsets.end());
  return kept;
}

void FastSampler::UpdateOccupancy(const OccupancyGrid::DensityFunction& density, uint64_t seed) {
  const int stride = occupancy_updates_ < occupancy_config_.warmup_updates ? 1 : occupancy_config_.update_stride;
  occupancy_.Update(density, seed, stride, stride == 1 ? 0 : occupancy_updates_ % stride);
  ++occupancy_updates_;
}

void FastSampler::SaveState(Checkpoint* checkpoint) const {
  const uint64_t n = occupancy_.config().resolution;
  checkpoint->SetTensor("sampler.occupancy_density", {n, n, n}, occupancy_.density());
}

void FastSampler::LoadState(const Checkpoint& checkpoint) {
  const std::vector<float>& density = checkpoint.Tensor("sampler.occupancy_density", occupancy_.density().size());
  occupancy_.density().assign(density.begin(), density.end());
  occupancy_.RefreshOccupancy();
}

void FastSampler::Reset() {
  occupancy_.Reset();
  occupancy_updates_ = 0;
}

}  // namespace nerf
