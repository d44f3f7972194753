#include "nerf/models/fast/fast_model.h"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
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

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

FastModel::FastModel(const FastModelConfig& config, const PreparedScene* scene)
    : config_((config.Check(), config)),
      scene_(scene),
      field_(config.field),
      params_(field_.layout.n_params()),
      grads_(field_.layout.n_params()),
      adam_(field_.layout.n_params(), AdamOptions{config.adam_beta1, config.adam_beta2, config.adam_epsilon}),
      sampler_(config, *scene),
      render_grid_(BakedRenderGridOptions{config.render_occupancy_factor, config.render_occupancy_points,
                                          config.render_occupancy_max_points, config.seed * 7919 + 1}),
      rays_(config, scene) {
  InitializeFastField(field_.layout, config.seed, params_.data());
  // The hash tables are updated sparsely, with their weight decay: d/dp of hash_l2 * sum(p^2) / (T F),
  // the same at every level.
  const HashGridConfig& grid = field_.layout.grid().config();
  const double full_level = std::ldexp(1.0, grid.log2_table_size) * grid.features;
  adam_.set_sparse_range(0, field_.layout.grid().n_params(),
                         static_cast<float>(2.0 * config_.hash_l2 / full_level));
  field_.threads.resize(omp_get_max_threads());
  for (ThreadState& t : field_.threads) t.grads.resize(field_.layout.n_params());
  if (RefinesCameras(config_, *scene_)) {
    cameras_ =
        std::make_unique<FastCameraRefiner>(config_.cameras, scene_, FastCameraRefiner::TrainingViewSlots(*scene_));
  }
  loop_.batch_rays = config.initial_batch_rays;
  loop_.batch_samples = config.batch_samples;
  loop_.distortion_weight = config.distortion_weight;
}

void FastModel::UpdateOccupancy() {
  sampler_.UpdateOccupancy(
      [this](const float* unit, size_t n, float* density) {
        ThreadState& state = field_.threads[omp_get_thread_num()];
        DensitiesAt(unit, n, &state.ctx, &state.raw, density);
      },
      config_.seed * 7919 + step());
}

void FastModel::EvaluateWave(const uint32_t* wave, size_t n, float* features, float* densities,
                             double* encode_seconds) {
  const double start = Now();
  const int dims = field_.layout.grid().config().output_dims();
  step_.wave_positions.resize(3 * n);
  // The hash features: each thread's half, level by level within each chunk.
#pragma omp parallel
  {
#pragma omp for schedule(static)
    for (size_t k = 0; k < n; ++k) std::copy_n(&step_.samples.positions[3 * wave[k]], 3, &step_.wave_positions[3 * k]);
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
    const size_t first = n * thread / n_threads, last = n * (thread + 1) / n_threads;
    for (size_t c0 = first; c0 < last; c0 += kGridChunkSamples) {
      const size_t count = std::min(kGridChunkSamples, last - c0);
      field_.layout.grid().Forward(params_.data(), &step_.wave_positions[3 * c0], count, features + dims * c0);
      field_.net.WeighLevels(features + dims * c0, count);
    }
  }
  *encode_seconds += Now() - start;
  // The densities: the density MLP only, in chunks of samples.
  const size_t chunk = 4096;
  const int n_chunks = static_cast<int>((n + chunk - 1) / chunk);
#pragma omp parallel
  {
    ThreadState& state = field_.threads[omp_get_thread_num()];
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const size_t s0 = c * chunk, count = std::min(chunk, n - s0);
      state.raw.resize(4 * count);
      state.ctx.features = Eigen::Map<const FastField<float>::Matrix>(features + dims * s0, dims, count);
      field_.net.ForwardFromFeatures(params_.data(), nullptr, count, &state.ctx, state.raw.data(),
                                     FieldPass::kInference);
      for (size_t k = 0; k < count; ++k) densities[s0 + k] = state.raw[4 * k + 3];
    }
  }
}

size_t FastModel::EncodeVisibleSamples(double* encode_seconds) {
  return sampler_.CutOccluded(
      static_cast<float>(config_.min_transmittance), field_.layout.grid().config().output_dims(),
      [&](const uint32_t* wave, size_t n, float* features, float* densities) {
        EvaluateWave(wave, n, features, densities, encode_seconds);
      },
      &step_.samples, &step_.features);
}

int FastModel::DrawRays() {
  rays_.Draw(loop_.batch_rays, step(), &step_.batch, &step_.jitter, &step_.samples);
  return loop_.batch_rays;
}

int FastModel::MarchSamples(int n_rays) {
  return sampler_.March(step_.batch, step_.jitter, n_rays, 2 * static_cast<size_t>(loop_.batch_samples),
                        &step_.samples);
}

FastLossTerms FastModel::LossAndMlpBackward(bool with_view_gradient, bool with_param_gradient) {
  const FastSamples& s = step_.samples;
  const int n_rays = s.n_rays(), dims = field_.layout.grid().config().output_dims();
  // Chunks of whole rays with about 4096 samples each.
  std::vector<int> chunk_first = {0};
  for (int r = 0; r < n_rays; ++r) {
    if (s.offsets[r + 1] - s.offsets[chunk_first.back()] >= 4096) chunk_first.push_back(r + 1);
  }
  if (chunk_first.back() != n_rays) chunk_first.push_back(n_rays);
  const int n_chunks = static_cast<int>(chunk_first.size()) - 1;
  std::vector<FastLossTerms> chunk_terms(n_chunks);
  const size_t mlp_begin = field_.layout.density_offset(), mlp_end = field_.layout.n_params();
  step_.d_features.resize(static_cast<size_t>(dims) * s.n_samples());
  if (with_view_gradient) step_.d_sh.resize(SphericalHarmonics4::kOutputs * n_rays);
  float* d_sh = with_view_gradient ? step_.d_sh.data() : nullptr;
  float* ray_errors = rays_.ErrorBuffer(n_rays);
#pragma omp parallel
  {
    ThreadState& state = field_.threads[omp_get_thread_num()];
    if (with_param_gradient) std::fill(state.grads.begin() + mlp_begin, state.grads.begin() + mlp_end, 0.0f);
    float* grads = with_param_gradient ? state.grads.data() : nullptr;
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const int r0 = chunk_first[c], r1 = chunk_first[c + 1];
      const size_t s0 = s.offsets[r0], count = s.offsets[r1] - s0;
      // data() + offset, not &v[offset]: a chunk may have no samples, and step_.features be empty.
      const Eigen::Map<const FastField<float>::Matrix> features(step_.features.data() + dims * s0, dims, count);
      chunk_terms[c] = FastChunkLossAndBackward(field_.net, params_.data(), s, r0, r1, features, &state.loss, grads,
                                                d_sh, ray_errors);
      if (count > 0) {
        std::memcpy(&step_.d_features[dims * s0], state.loss.d_features.data(), sizeof(float) * dims * count);
        field_.net.WeighLevels(&step_.d_features[dims * s0], count);  // to d loss / d grid output
      }
    }
  }
  // Sum the per-thread MLP gradients in a fixed order, and the chunks' terms.
  if (with_param_gradient) {
    std::fill(grads_.begin() + mlp_begin, grads_.end(), 0.0f);
    for (const ThreadState& state : field_.threads) {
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
  const size_t grid_params = field_.layout.grid().n_params(), total = step_.samples.n_samples();
  const int dims = field_.layout.grid().config().output_dims();
#pragma omp parallel
  {
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
#pragma omp for schedule(static)
    for (size_t k = 0; k < grid_params; ++k) grads_[k] = 0.0f;
    for (size_t c0 = 0; c0 < total; c0 += kGridChunkSamples) {
      const size_t count = std::min(kGridChunkSamples, total - c0);
      field_.layout.grid().Backward(&step_.samples.positions[3 * c0], count, &step_.d_features[dims * c0],
                                    grads_.data(), thread, n_threads);
    }
  }
}

std::string FastModel::NonFiniteGradient(double loss, bool cameras_finite) const {
  // The tables' gradients are finite exactly when d loss / d features is (the scatter multiplies
  // it by trilinear weights in [0, 1]), and that is the smaller buffer to check.
  const size_t mlp_begin = field_.layout.density_offset();
  std::string stage = NonFiniteStage(loss, grads_.data() + mlp_begin, field_.layout.n_params() - mlp_begin);
  if (stage.empty()) stage = NonFiniteStage(0.0, step_.d_features.data(), step_.d_features.size());
  if (stage.empty() && !cameras_finite) stage = "camera gradients";
  return stage;
}

void FastModel::ResizeBatchAndUpdateOccupancy(int n_rays, size_t marched, size_t visible) {
  // Rays per step follow the cost of each ray: its visible samples, and half of the occluded ones
  // whose density was evaluated (those are encoded and take the density MLP, but none of the rest).
  const double cost_per_ray = std::max(1.0, (visible + 0.5 * (sampler_.last_evaluated() - visible)) / n_rays);
  loop_.mean_samples_per_ray = static_cast<double>(marched) / n_rays;
  loop_.batch_rays = std::clamp(static_cast<int>(loop_.batch_samples / cost_per_ray), 256, config_.max_batch_rays);
  if (adam_.step() % config_.occupancy.update_interval == 0) UpdateOccupancy();
}

void FastModel::SettleCameras(StepStats* stats) {
  switch (cameras_->Settle(adam_.step(), loop_.run_progress, stats->camera_correction_deg, &stats->event)) {
    case FastCameraRefiner::Settling::kRestartField:
      RestartField();
      stats->field_restarted = true;
      break;
    case FastCameraRefiner::Settling::kHeldForGoodPoses:
      stats->camera_correction_deg = 0;
      break;
    case FastCameraRefiner::Settling::kNone:
      break;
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
  FastStepTimings& timings = loop_.timings;
  if (cameras_) {
    field_.net.set_level_weights(CoarseToFineWeights(field_.layout.grid().config().levels, loop_.run_progress,
                                                     config_.cameras.coarse_to_fine_end));
  }
  const int drawn_rays = DrawRays();
  const bool refine_cameras = cameras_ && cameras_->RefinesAt(adam_.step());
  if (cameras_ && cameras_->CorrectsRaysAt(adam_.step())) cameras_->CorrectRays(&step_.batch);
  lap(&timings.sample);
  const int n_rays = MarchSamples(drawn_rays);
  lap(&timings.march);
  const size_t marched = step_.samples.n_samples();
  double encode_seconds = 0;
  const size_t visible = EncodeVisibleSamples(&encode_seconds);  // from here on, the visible samples
  SetDistortionTerm(loop_.distortion_weight > 0 && adam_.step() >= config_.distortion_start_step);
  lap(&timings.visibility);
  timings.visibility -= encode_seconds;
  timings.encode += encode_seconds;
  timings.samples += marched;
  timings.evaluated += sampler_.last_evaluated();
  timings.occluded += marched - visible;
  loop_.occluded_fraction = marched > 0 ? static_cast<double>(marched - visible) / marched : 0;
  const FastLossTerms terms = LossAndMlpBackward(refine_cameras);
  rays_.RecordErrors(step_.batch, n_rays);
  lap(&timings.field);
  HashBackward();
  lap(&timings.hash_backward);
  const bool cameras_finite = !refine_cameras || CameraBackward(cameras_.get());
  lap(&timings.cameras);

  StepStats stats;
  stats.loss = terms.squared_error / (3.0 * n_rays);
  loop_.mean_distortion = terms.distortion / n_rays;
  stats.psnr = Psnr(stats.loss);
  const double field_progress = cameras_ ? cameras_->FieldProgress(loop_.run_progress) : loop_.run_progress;
  stats.learning_rate = FastLearningRate(config_, adam_.step(), field_progress);
  stats.non_finite = NonFiniteGradient(stats.loss, cameras_finite);
  if (!stats.non_finite.empty()) return stats;  // the parameters stay as they were
  adam_.Step(stats.learning_rate, grads_.data(), params_.data());
  if (refine_cameras) cameras_->corrections().Step(loop_.run_progress, std::min(n_rays, config_.cameras.max_rays));
  if (cameras_) stats.camera_correction_deg = MeanRotationCorrectionDeg(cameras_->corrections());
  lap(&timings.adam);
  ResizeBatchAndUpdateOccupancy(n_rays, marched, visible);
  lap(&timings.occupancy);
  if (refine_cameras) SettleCameras(&stats);  // last, so that a new field starts as a new model's does
  return stats;
}

}  // namespace nerf
