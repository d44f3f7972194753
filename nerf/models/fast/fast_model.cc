#include "nerf/models/fast/fast_model.h"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <chrono>
#include <numeric>
#include <sstream>

#include "nerf/core/jet_eval.h"
#include "nerf/core/kernels.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/rendering/volume_rendering.h"
#include "util/error.h"

namespace nerf {

namespace {

// The hash grid's forward and scatter run level by level over chunks of this many samples, so a
// chunk's features (32 floats a sample) stay in the core's cache across the levels; over the whole
// batch, every level streamed all of it (33 MB on lego). Lego, 150 steps of fast_profile: encoding
// and scatter 11.4 s at 2048 and 4096, 12.4-12.5 at 8192 and 16384, 13.9-14.8 unchunked.
constexpr size_t kGridChunkSamples = 4096;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

FastModel::FastModel(const FastModelConfig& config, const PreparedScene* scene)
    : config_((config.Check(), config)),
      scene_(scene),
      layout_(config.field_for(scene->space)),
      field_(layout_),
      box_(MakeSamplingBox(*scene, config)),
      occupancy_(config.occupancy, box_.min, box_.max, box_.step),
      params_(layout_.n_params()),
      grads_(layout_.n_params()),
      adam_(layout_.n_params(), AdamOptions{config.adam_beta1, config.adam_beta2, config.adam_epsilon}),
      batch_rays_(config.initial_batch_rays),
      // The sampling box's step is 1 / marching_steps of its diagonal, 1 / ndc_depth_steps of NDC's
      // depth range.
      distortion_scale_(1.0f / (box_.step * (scene->space.ndc ? config.ndc_depth_steps : config.marching_steps))),
      distortion_weight_(config.distortion_weight_for(scene->space)),
      batch_samples_(config.batch_samples_for(scene->space)) {
  InitializeFastField(layout_, config.seed, params_.data());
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
  // The hash tables are updated sparsely, with their weight decay: d/dp of hash_l2 * sum(p^2) / (T F),
  // the same at every level.
  const HashGridConfig& grid = layout_.grid().config();
  const double full_level = std::ldexp(1.0, grid.log2_table_size) * grid.features;
  adam_.set_sparse_range(0, layout_.grid().n_params(),
                         static_cast<float>(2.0 * config_.hash_l2_for(scene->space) / full_level));
  threads_.resize(omp_get_max_threads());
  for (ThreadState& t : threads_) t.grads.resize(layout_.n_params());
  if (RefinesCameras(config_, *scene_)) {
    camera_of_view_.assign(scene_->views.size(), -1);
    const std::vector<int> train = scene_->ViewsInSplit(Split::kTrain);
    for (size_t k = 0; k < train.size(); ++k) camera_of_view_[train[k]] = static_cast<int>(k);
    cameras_ = std::make_unique<CameraCorrections>(static_cast<int>(train.size()), config_.cameras);
  }
}

bool FastModel::TrainsOnRandomBackgrounds() const { return nerf::TrainsOnRandomBackgrounds(config_, *scene_); }

void FastModel::UpdateOccupancy() {
  const int stride =
      occupancy_updates_ < config_.occupancy.warmup_updates ? 1 : config_.occupancy.update_stride;
  occupancy_.Update(
      [this](const float* unit, size_t n, float* density) {
        ThreadState& state = threads_[omp_get_thread_num()];
        DensitiesAt(unit, n, &state.ctx, &state.raw, density);
      },
      config_.seed * 7919 + step(), stride, stride == 1 ? 0 : occupancy_updates_ % stride);
  ++occupancy_updates_;
}

void FastModel::EvaluateWave(const uint32_t* wave, size_t n, float* features, float* densities,
                             double* encode_seconds) {
  const double start = Now();
  const int dims = layout_.grid().config().output_dims();
  wave_positions_.resize(3 * n);
  // The hash features: each thread's half, level by level within each chunk.
#pragma omp parallel
  {
#pragma omp for schedule(static)
    for (size_t k = 0; k < n; ++k) std::copy_n(&samples_.positions[3 * wave[k]], 3, &wave_positions_[3 * k]);
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
    const size_t first = n * thread / n_threads, last = n * (thread + 1) / n_threads;
    for (size_t c0 = first; c0 < last; c0 += kGridChunkSamples) {
      const size_t count = std::min(kGridChunkSamples, last - c0);
      layout_.grid().Forward(params_.data(), &wave_positions_[3 * c0], count, features + dims * c0);
      field_.WeighLevels(features + dims * c0, count);
    }
  }
  *encode_seconds += Now() - start;
  // The densities: the density MLP only, in chunks of samples.
  const size_t chunk = 4096;
  const int n_chunks = static_cast<int>((n + chunk - 1) / chunk);
#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const size_t s0 = c * chunk, count = std::min(chunk, n - s0);
      state.raw.resize(4 * count);
      state.ctx.features = Eigen::Map<const FastField<float>::Matrix>(features + dims * s0, dims, count);
      field_.ForwardFromFeatures(params_.data(), nullptr, count, &state.ctx, state.raw.data(), FieldPass::kInference);
      for (size_t k = 0; k < count; ++k) densities[s0 + k] = state.raw[4 * k + 3];
    }
  }
}

size_t FastModel::EncodeVisibleSamples(double* encode_seconds) {
  FastSamples& s = samples_;
  const int n_rays = s.n_rays(), dims = layout_.grid().config().output_dims();
  features_.resize(static_cast<size_t>(dims) * s.n_samples());  // in the order evaluated
  size_t evaluated = 0;
  auto wave_densities = [&](const uint32_t* wave, size_t n, float* densities) {
    EvaluateWave(wave, n, &features_[dims * evaluated], densities, encode_seconds);
    evaluated += n;
  };
  const OccludedSampleCut cut = CutOccludedSamples(s.counts, s.offsets, s.deltas.data(),
                                                   static_cast<float>(config_.min_transmittance),
                                                   kFirstWaveSamples, wave_densities);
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
      std::copy_n(&features_[dims * slot], dims * run, &spare_features_[dims * (to + k)]);
    }
  }
  s.t.swap(spare_t_);
  s.deltas.swap(spare_deltas_);
  s.positions.swap(spare_positions_);
  s.directions.swap(spare_directions_);
  features_.swap(spare_features_);
  s.counts.assign(cut.visible.begin(), cut.visible.end());
  s.offsets.assign(visible_offsets.begin(), visible_offsets.end());
  return kept;
}

int FastModel::DrawRays() {
  const int n_rays = batch_rays_;
  if (!sampler_ && !error_sampler_) {  // made on first use: a model loaded to render has no pixels
    if (config_.error_sampling > 0) {
      ErrorMapOptions options;
      options.mined_fraction = config_.error_sampling;
      options.correction = config_.error_sampling_correction;
      options.seed = config_.seed;
      error_sampler_ = std::make_unique<ErrorMapSampler>(scene_, options);
    } else {
      RayBatchOptions options;
      options.seed = config_.seed;
      sampler_ = std::make_unique<RayBatchSampler>(scene_, options);
    }
  }
  if (error_sampler_) {
    error_sampler_->Sample(n_rays, &batch_, &samples_.ray_weights);
  } else {
    sampler_->Sample(n_rays, step(), &batch_);
    samples_.ray_weights.clear();
  }
  // Per ray: its lattice's jitter, the background it is composited on, and its target seen on that
  // background (the target pixel is stored composited on white: c a + (1 - a) -> c a + b (1 - a)).
  const bool random_background = TrainsOnRandomBackgrounds();
  const bool composite_on_background = scene_->white_background || random_background;
  jitter_.resize(n_rays);
  samples_.backgrounds.assign(composite_on_background ? 3 * n_rays : 0, 1.0f);
  samples_.targets.assign(batch_.targets.begin(), batch_.targets.end());
#pragma omp parallel for schedule(static)
  for (int r = 0; r < n_rays; ++r) {
    RandomStream random(config_.seed, batch_.ray_ids[r]);
    jitter_[r] = random.Uniform();
    if (!random_background) continue;
    for (int c = 0; c < 3; ++c) {
      samples_.backgrounds[3 * r + c] = static_cast<float>(random.Uniform());
      samples_.targets[3 * r + c] += (samples_.backgrounds[3 * r + c] - 1.0f) * (1.0f - batch_.alphas[r]);
    }
  }
  return n_rays;
}

int FastModel::MarchSamples(int n_rays) {
  FastSamples& s = samples_;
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
      if (!MakeRayLattice(batch_.rays[r], box_, jitter_[r], &lattices_[r])) lattices_[r] = RayLattice();  // no points
      march_slots_[r] = r;
    }
    MarchSegments(batch_.rays.data(), lattices_.data(), &march_slots_[begin], end - begin, march_indices_.data(), box_,
                  occupancy_, config_.max_samples_per_ray, nullptr, &s.counts[begin]);
  }
  // At most about twice batch_samples per step: the first steps, while the grid is still fully
  // occupied, would otherwise march ten times that through the initial ray count.
  size_t kept_samples = 0;
  int kept_rays = 0;
  while (kept_rays < n_rays && kept_samples < 2 * static_cast<size_t>(batch_samples_)) {
    kept_samples += s.counts[kept_rays++];
  }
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
    const Ray<float>& ray = batch_.rays[r];
    float* t = s.t.data() + s.offsets[r];
    MarchRay(ray, jitter_[r], box_, occupancy_, config_.max_samples_per_ray, t, s.deltas.data() + s.offsets[r]);
    for (int k = 0; k < s.counts[r]; ++k) {
      const size_t i = s.offsets[r] + k;
      SamplePosition(ray, t[k], box_, &s.positions[3 * i]);
      for (int c = 0; c < 3; ++c) s.directions[3 * i + c] = ray.viewdir[c];
    }
  }
  return n_rays;
}

void FastModel::SetDistortionTerm(bool on) {
  FastSamples& s = samples_;
  s.distortion_weight = on ? distortion_weight_ : 0.0;
  s.distortion_width = box_.step * distortion_scale_;
  if (!on) {
    s.distortion_distance.clear();
    return;
  }
  s.distortion_distance.resize(s.n_samples());
#pragma omp parallel for schedule(dynamic, 256)
  for (int r = 0; r < s.n_rays(); ++r) {
    if (s.counts[r] == 0) continue;
    RayLattice lattice;
    MakeRayLattice(batch_.rays[r], box_, jitter_[r], &lattice);
    for (size_t i = s.offsets[r]; i < s.offsets[r + 1]; ++i) {
      s.distortion_distance[i] = lattice.LatticeDistance(s.t[i]) * distortion_scale_;
    }
  }
}

FastLossTerms FastModel::LossAndMlpBackward(bool with_view_gradient, bool with_param_gradient) {
  const FastSamples& s = samples_;
  const int n_rays = s.n_rays(), dims = layout_.grid().config().output_dims();
  // Chunks of whole rays with about 4096 samples each.
  std::vector<int> chunk_first = {0};
  for (int r = 0; r < n_rays; ++r) {
    if (s.offsets[r + 1] - s.offsets[chunk_first.back()] >= 4096) chunk_first.push_back(r + 1);
  }
  if (chunk_first.back() != n_rays) chunk_first.push_back(n_rays);
  const int n_chunks = static_cast<int>(chunk_first.size()) - 1;
  std::vector<FastLossTerms> chunk_terms(n_chunks);
  const size_t mlp_begin = layout_.density_offset(), mlp_end = layout_.n_params();
  d_features_.resize(static_cast<size_t>(dims) * s.n_samples());
  if (with_view_gradient) d_sh_.resize(SphericalHarmonics4::kOutputs * n_rays);
  float* d_sh = with_view_gradient ? d_sh_.data() : nullptr;
  if (error_sampler_) ray_squared_errors_.resize(n_rays);
  float* ray_errors = error_sampler_ ? ray_squared_errors_.data() : nullptr;
#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
    if (with_param_gradient) std::fill(state.grads.begin() + mlp_begin, state.grads.begin() + mlp_end, 0.0f);
    float* grads = with_param_gradient ? state.grads.data() : nullptr;
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const int r0 = chunk_first[c], r1 = chunk_first[c + 1];
      const size_t s0 = s.offsets[r0], count = s.offsets[r1] - s0;
      // data() + offset, not &v[offset]: a chunk may have no samples, and features_ be empty.
      const Eigen::Map<const FastField<float>::Matrix> features(features_.data() + dims * s0, dims, count);
      chunk_terms[c] =
          FastChunkLossAndBackward(field_, params_.data(), s, r0, r1, features, &state.loss, grads, d_sh, ray_errors);
      if (count > 0) {
        std::memcpy(&d_features_[dims * s0], state.loss.d_features.data(), sizeof(float) * dims * count);
        field_.WeighLevels(&d_features_[dims * s0], count);  // to d loss / d grid output
      }
    }
  }
  // Sum the per-thread MLP gradients in a fixed order, and the chunks' terms.
  if (with_param_gradient) {
    std::fill(grads_.begin() + mlp_begin, grads_.end(), 0.0f);
    for (const ThreadState& state : threads_) {
      for (size_t k = mlp_begin; k < mlp_end; ++k) grads_[k] += state.grads[k];
    }
  }
  FastLossTerms terms;
  for (const FastLossTerms& t : chunk_terms) {
    terms.squared_error += t.squared_error;
    terms.distortion += t.distortion;
    terms.weighted_squared_error += t.weighted_squared_error;
    terms.weighted_distortion += t.weighted_distortion;
  }
  return terms;
}

void FastModel::HashBackward() {
  // Each thread scatters its own levels.
  const size_t grid_params = layout_.grid().n_params(), total = samples_.n_samples();
  const int dims = layout_.grid().config().output_dims();
#pragma omp parallel
  {
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
#pragma omp for schedule(static)
    for (size_t k = 0; k < grid_params; ++k) grads_[k] = 0.0f;
    for (size_t c0 = 0; c0 < total; c0 += kGridChunkSamples) {
      const size_t count = std::min(kGridChunkSamples, total - c0);
      layout_.grid().Backward(&samples_.positions[3 * c0], count, &d_features_[dims * c0], grads_.data(), thread,
                              n_threads);
    }
  }
}

StepStats FastModel::Step() {
  DropRenderOccupancy();
  double clock = Now();
  auto lap = [&clock](double* stage) {
    const double now = Now();
    *stage += now - clock;
    clock = now;
  };
  if (cameras_) {
    field_.set_level_weights(CoarseToFineWeights(layout_.grid().config().levels, run_progress_,
                                                 config_.cameras.coarse_to_fine_end));
  }
  const int drawn_rays = DrawRays();
  // Before the field's start_step the corrections are zero, unless the field has started over on
  // them; they are refined from then on either way, except while they are held at zero for good
  // poses.
  const bool refine_cameras =
      cameras_ && adam_.step() >= config_.cameras.start_step && !CamerasHeldForGoodPoses();
  if (refine_cameras || (cameras_ && steps_before_restart_ > 0)) CorrectRays(*cameras_);
  lap(&timings_.sample);
  const int n_rays = MarchSamples(drawn_rays);
  lap(&timings_.march);
  const size_t marched = samples_.n_samples();
  double encode_seconds = 0;
  const size_t total = EncodeVisibleSamples(&encode_seconds);  // from here on, the visible samples
  SetDistortionTerm(distortion_weight_ > 0 && adam_.step() >= config_.distortion_start_step);
  lap(&timings_.visibility);
  timings_.visibility -= encode_seconds;
  timings_.encode += encode_seconds;
  timings_.samples += marched;
  timings_.evaluated += last_evaluated_;
  timings_.occluded += marched - total;
  last_occluded_fraction_ = marched > 0 ? static_cast<double>(marched - total) / marched : 0;
  const FastLossTerms terms = LossAndMlpBackward(refine_cameras);
  if (error_sampler_) error_sampler_->Record(batch_, ray_squared_errors_.data(), n_rays);
  lap(&timings_.field);
  HashBackward();
  lap(&timings_.hash_backward);
  const bool cameras_finite = !refine_cameras || CameraBackward(cameras_.get());
  lap(&timings_.cameras);

  StepStats stats;
  stats.loss = terms.squared_error / (3.0 * n_rays);
  mean_distortion_ = terms.distortion / n_rays;
  stats.psnr = Psnr(stats.loss);
  stats.learning_rate = FastLearningRate(config_, scene_->space, adam_.step(), FieldProgress());
  // The tables' gradients are finite exactly when d loss / d features is (the scatter multiplies
  // it by trilinear weights in [0, 1]), and that is the smaller buffer to check.
  const size_t mlp_begin = layout_.density_offset();
  stats.non_finite = NonFiniteStage(stats.loss, grads_.data() + mlp_begin, layout_.n_params() - mlp_begin);
  if (stats.non_finite.empty()) stats.non_finite = NonFiniteStage(0.0, d_features_.data(), d_features_.size());
  if (stats.non_finite.empty() && !cameras_finite) stats.non_finite = "camera gradients";
  if (!stats.non_finite.empty()) return stats;  // the parameters stay as they were
  adam_.Step(stats.learning_rate, grads_.data(), params_.data());
  if (refine_cameras) cameras_->Step(run_progress_, std::min(n_rays, config_.cameras.max_rays));
  if (cameras_) stats.camera_correction_deg = MeanRotationCorrectionDeg(*cameras_);
  lap(&timings_.adam);

  // Rays per step follow the cost of each ray: its visible samples, and half of the occluded ones
  // whose density was evaluated (those are encoded and take the density MLP, but none of the rest).
  const double cost_per_ray = std::max(1.0, (total + 0.5 * (last_evaluated_ - total)) / n_rays);
  mean_samples_per_ray_ = static_cast<double>(marched) / n_rays;
  batch_rays_ = std::clamp(static_cast<int>(batch_samples_ / cost_per_ray), 256, config_.max_batch_rays);
  if (adam_.step() % config_.occupancy.update_interval == 0) UpdateOccupancy();
  lap(&timings_.occupancy);
  // Last, so that the new field starts as a new model's does.
  if (refine_cameras) SettleCameras(&stats);
  return stats;
}

}  // namespace nerf
