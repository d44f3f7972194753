#include "nerf/fast_model.h"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <chrono>
#include <numeric>
#include <sstream>

#include "nerf/distortion_loss.h"
#include "nerf/jet_eval.h"
#include "nerf/kernels.h"
#include "nerf/volume_rendering.h"
#include "util/error.h"

namespace nerf {

void FastModelConfig::Check() const {
  field.Check();
  occupancy.Check();
  if (marching_steps < 16) throw InputError("marching_steps must be >= 16");
  if (!(outer_lattice_scale >= 1 && outer_lattice_scale <= 64)) throw InputError("outer_lattice_scale must be in [1, 64]");
  if (ndc_depth_steps < 16) throw InputError("ndc_depth_steps must be >= 16");
  if (max_samples_per_ray < 1) throw InputError("max_samples_per_ray must be >= 1");
  if (batch_samples < 1024) throw InputError("batch_samples must be >= 1024");
  if (initial_batch_rays < 1 || max_batch_rays < initial_batch_rays) {
    throw InputError("need 1 <= initial_batch_rays <= max_batch_rays");
  }
  if (!(learning_rate > 0) || !(lrate_decay > 0)) throw InputError("learning_rate and lrate_decay must be > 0");
  if (!(adam_epsilon > 0)) throw InputError("adam_epsilon must be > 0 (Adam divides by sqrt(v) + epsilon)");
  if (distortion_start_step < 0) throw InputError("distortion_start_step must be >= 0");
  if (!(budget_decay > 0 && budget_decay <= 1)) throw InputError("budget_decay must be in (0, 1]");
  if (!(min_transmittance >= 0 && min_transmittance < 1)) throw InputError("min_transmittance must be in [0, 1)");
  if (!(distortion_weight >= 0) || !(distortion_weight_ndc >= 0) || !(distortion_weight_360 >= 0)) {
    throw InputError("distortion_weight, distortion_weight_ndc and distortion_weight_360 must be >= 0");
  }
}

SamplingBox MakeSamplingBox(const PreparedScene& scene, const FastModelConfig& config) {
  SamplingBox box;
  if (scene.space.ndc) {
    box.min = Eigen::Vector3f(-1.5f, -1.5f, -1.0f);
    box.max = Eigen::Vector3f(1.5f, 1.5f, 1.0f);
    box.step = 2.0f / config.ndc_depth_steps;
  } else if (scene.space.contracted) {
    box.contracted = true;
    box.min = Eigen::Vector3f::Constant(-2.0f);
    box.max = Eigen::Vector3f::Constant(2.0f);
    box.step = (box.max - box.min).norm() / config.marching_steps;
    box.outer_range = static_cast<float>(1.0 / config.outer_lattice_scale);
  } else {
    const Eigen::Vector3d focus = FocusPoint(scene);
    double distance = 0;
    for (const PreparedView& view : scene.views) {
      distance += (view.world_from_cam.block<3, 1>(0, 3) - focus).norm();
    }
    distance /= scene.views.size();
    const PinholeCamera& camera = scene.views.front().camera;
    const double half = distance * 0.5 * camera.width / camera.fx;
    box.min = (focus.array() - half).cast<float>();
    box.max = (focus.array() + half).cast<float>();
    box.step = (box.max - box.min).norm() / config.marching_steps;
  }
  return box;
}

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

FastModel::FastModel(const FastModelConfig& config, const PreparedScene* scene)
    : config_((config.Check(), config)),
      scene_(scene),
      layout_(config.field),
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
      distortion_weight_(config.distortion_weight_for(scene->space)) {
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
  adam_.set_sparse_range(0, layout_.grid().n_params());
  threads_.resize(omp_get_max_threads());
  for (ThreadState& t : threads_) t.grads.resize(layout_.n_params());
}

bool TrainsOnRandomBackgrounds(const FastModelConfig& config, const PreparedScene& scene) {
  if (scene.has_alpha) return scene.white_background && config.random_background;
  return config.random_background_opaque && !scene.space.contracted;
}

bool FastModel::TrainsOnRandomBackgrounds() const { return nerf::TrainsOnRandomBackgrounds(config_, *scene_); }

void FastModel::UpdateOccupancy() {
  const int stride =
      occupancy_updates_ < config_.occupancy.warmup_updates ? 1 : config_.occupancy.update_stride;
  occupancy_.Update(
      [this](const float* unit, size_t n, float* density) {
        ThreadState& state = threads_[omp_get_thread_num()];
        state.raw.resize(4 * n);
        field_.Forward(params_.data(), unit, nullptr, n, &state.ctx, state.raw.data());
        for (size_t k = 0; k < n; ++k) density[k] = state.raw[4 * k + 3];
      },
      config_.seed * 7919 + adam_.step(), stride, stride == 1 ? 0 : occupancy_updates_ % stride);
  ++occupancy_updates_;
}

size_t FastModel::DropOccludedSamples(int n_rays, int dims) {
  // Densities of every marched sample (density MLP only), in chunks of samples.
  const size_t total = offsets_[n_rays];
  densities_.resize(total);
  const size_t chunk = 4096;
  const int n_chunks = static_cast<int>((total + chunk - 1) / chunk);
#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const size_t s0 = c * chunk, count = std::min(chunk, total - s0);
      state.raw.resize(4 * count);
      state.ctx.features = Eigen::Map<const FastField<float>::Matrix>(&features_[dims * s0], dims, count);
      field_.ForwardFromFeatures(params_.data(), nullptr, count, &state.ctx, state.raw.data());
      for (size_t k = 0; k < count; ++k) densities_[s0 + k] = state.raw[4 * k + 3];
    }
  }
  // Per ray, the samples up to the one after which less than min_transmittance of the light is left:
  // exactly the samples rendering composites.
  std::vector<int> visible(n_rays);
#pragma omp parallel for schedule(dynamic, 256)
  for (int r = 0; r < n_rays; ++r) {
    float transmittance = 1.0f;
    int n = 0;
    while (n < counts_[r] && transmittance >= config_.min_transmittance) {
      const size_t i = offsets_[r] + n;
      float alpha;
      AlphaFromDensity{deltas_[i]}(&densities_[i], &alpha);
      const float step_in[2] = {transmittance, alpha};
      float step_out[2];
      CompositeStep()(step_in, step_out);
      transmittance = step_out[1];
      ++n;
    }
    visible[r] = n;
  }
  std::vector<size_t> visible_offsets(n_rays + 1, 0);
  for (int r = 0; r < n_rays; ++r) visible_offsets[r + 1] = visible_offsets[r] + visible[r];
  const size_t kept = visible_offsets[n_rays];
  if (kept == total) return kept;
  // Gather the visible samples into the spare buffers, then swap them in.
  spare_t_.resize(kept);
  spare_deltas_.resize(kept);
  spare_positions_.resize(3 * kept);
  spare_directions_.resize(3 * kept);
  spare_features_.resize(static_cast<size_t>(dims) * kept);
#pragma omp parallel for schedule(dynamic, 256)
  for (int r = 0; r < n_rays; ++r) {
    const size_t from = offsets_[r], to = visible_offsets[r], n = visible[r];
    std::copy_n(&t_[from], n, &spare_t_[to]);
    std::copy_n(&deltas_[from], n, &spare_deltas_[to]);
    std::copy_n(&positions_[3 * from], 3 * n, &spare_positions_[3 * to]);
    std::copy_n(&directions_[3 * from], 3 * n, &spare_directions_[3 * to]);
    std::copy_n(&features_[dims * from], dims * n, &spare_features_[dims * to]);
  }
  t_.swap(spare_t_);
  deltas_.swap(spare_deltas_);
  positions_.swap(spare_positions_);
  directions_.swap(spare_directions_);
  features_.swap(spare_features_);
  for (int r = 0; r < n_rays; ++r) counts_[r] = visible[r];
  offsets_.assign(visible_offsets.begin(), visible_offsets.end());
  return kept;
}

StepStats FastModel::Step() {
  if (!sampler_) {
    sampler_ = std::make_unique<RayBatchSampler>(scene_, RayBatchOptions{false, 0, 0.5, config_.seed});
  }
  int n_rays = batch_rays_;
  double clock = Now();
  auto lap = [&clock](double* stage) {
    const double now = Now();
    *stage += now - clock;
    clock = now;
  };
  sampler_->Sample(n_rays, adam_.step(), &batch_);
  lap(&timings_.sample);

  // March: count, then place the samples.
  counts_.resize(n_rays);
  std::vector<float> jitter(n_rays);
  const bool white = scene_->white_background;
  // Per ray: the background it is composited on, and its target seen on that background (the target
  // pixel is stored composited on white: c a + (1 - a) -> c a + b (1 - a)).
  const bool random_background = TrainsOnRandomBackgrounds();
  const bool composite_on_background = white || random_background;
  backgrounds_.resize(3 * n_rays);
  targets_.assign(batch_.targets.begin(), batch_.targets.end());
  for (int r = 0; r < n_rays; ++r) {
    RandomStream random(config_.seed, batch_.ray_ids[r]);
    jitter[r] = random.Uniform();
    for (int c = 0; c < 3; ++c) {
      backgrounds_[3 * r + c] = random_background ? static_cast<float>(random.Uniform()) : 1.0f;
      targets_[3 * r + c] += (backgrounds_[3 * r + c] - 1.0f) * (1.0f - batch_.alphas[r]);
    }
  }
#pragma omp parallel for schedule(dynamic, 64)
  for (int r = 0; r < n_rays; ++r) {
    counts_[r] = MarchRay(batch_.rays[r], jitter[r], box_, occupancy_, config_.max_samples_per_ray, nullptr);
  }
  // At most about twice batch_samples per step: the first steps, while the grid is still fully
  // occupied, would otherwise march ten times that through the initial ray count.
  size_t kept_samples = 0;
  int kept_rays = 0;
  while (kept_rays < n_rays && kept_samples < 2 * static_cast<size_t>(config_.batch_samples)) {
    kept_samples += counts_[kept_rays++];
  }
  n_rays = kept_rays;
  offsets_.resize(n_rays + 1);
  offsets_[0] = 0;
  for (int r = 0; r < n_rays; ++r) offsets_[r + 1] = offsets_[r] + counts_[r];
  const int dims = layout_.grid().config().output_dims();
  {
    const size_t total = offsets_[n_rays];
    t_.resize(total);
    deltas_.resize(total);
    positions_.resize(3 * total);
    directions_.resize(3 * total);
    features_.resize(static_cast<size_t>(dims) * total);
  }
#pragma omp parallel for schedule(dynamic, 64)
  for (int r = 0; r < n_rays; ++r) {
    const Ray<float>& ray = batch_.rays[r];
    float* t = t_.data() + offsets_[r];
    MarchRay(ray, jitter[r], box_, occupancy_, config_.max_samples_per_ray, t, deltas_.data() + offsets_[r]);
    for (int s = 0; s < counts_[r]; ++s) {
      const size_t i = offsets_[r] + s;
      SamplePosition(ray, t[s], box_, &positions_[3 * i]);
      for (int k = 0; k < 3; ++k) directions_[3 * i + k] = ray.viewdir[k];
    }
  }

  // Hash encoding of the whole batch, level by level within each thread's half.
#pragma omp parallel
  {
    const size_t total = offsets_[n_rays];
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
    const size_t first = total * thread / n_threads, last = total * (thread + 1) / n_threads;
    layout_.grid().Forward(params_.data(), &positions_[3 * first], last - first, &features_[dims * first]);
  }
  const size_t marched = offsets_[n_rays];
  const size_t visible = DropOccludedSamples(n_rays, dims);
  const size_t total = visible;  // from here on, the visible samples
  d_features_.resize(static_cast<size_t>(dims) * total);
  lap(&timings_.march);
  timings_.samples += marched;
  timings_.occluded += marched - visible;
  last_occluded_fraction_ = marched > 0 ? static_cast<double>(marched - visible) / marched : 0;
  // Chunks of whole rays with about 4096 samples each.
  std::vector<int> chunk_first = {0};
  for (int r = 0; r < n_rays; ++r) {
    if (offsets_[r + 1] - offsets_[chunk_first.back()] >= 4096) chunk_first.push_back(r + 1);
  }
  if (chunk_first.back() != n_rays) chunk_first.push_back(n_rays);
  const int n_chunks = static_cast<int>(chunk_first.size()) - 1;
  std::vector<double> chunk_se(n_chunks, 0.0), chunk_distortion(n_chunks, 0.0);
  const float inv_count = 1.0f / (3.0f * n_rays);
  const bool distortion_on = distortion_weight_ > 0 && adam_.step() >= config_.distortion_start_step;
  const size_t mlp_begin = layout_.density_offset(), mlp_end = layout_.n_params();

#pragma omp parallel
  {
    ThreadState& state = threads_[omp_get_thread_num()];
    std::fill(state.grads.begin() + mlp_begin, state.grads.begin() + mlp_end, 0.0f);
    std::vector<double> deltas(config_.max_samples_per_ray);
#pragma omp for schedule(dynamic)
    for (int c = 0; c < n_chunks; ++c) {
      const int r0 = chunk_first[c], r1 = chunk_first[c + 1];
      const size_t s0 = offsets_[r0], count = offsets_[r1] - s0;
      state.raw.resize(4 * count);
      state.d_raw.assign(4 * count, 0.0f);
      if (count > 0) {
        state.ctx.features = Eigen::Map<const FastField<float>::Matrix>(&features_[dims * s0], dims, count);
        field_.ForwardFromFeatures(params_.data(), &directions_[3 * s0], count, &state.ctx, state.raw.data());
      }
      double se = 0, distortion_sum = 0;
      for (int r = r0; r < r1; ++r) {
        const size_t local = offsets_[r] - s0;
        RayRenderOutput<float> out;
        const float* background = composite_on_background ? &backgrounds_[3 * r] : nullptr;
        std::copy(&deltas_[offsets_[r]], &deltas_[offsets_[r]] + counts_[r], deltas.begin());
        CompositeRayWithDeltas(state.raw.data() + 4 * local, &t_[offsets_[r]], deltas.data(), counts_[r],
                               static_cast<const float*>(nullptr), background, &state.composite, &out);
        float d_rgb[3];
        for (int ch = 0; ch < 3; ++ch) {
          float value;
          d_rgb[ch] = Derivative1(SquaredError{targets_[3 * r + ch]}, out.rgb[ch], &value) * inv_count;
          se += value;
        }
        const float* d_weight = nullptr;
        if (distortion_on && counts_[r] > 0) {
          const int n = counts_[r];
          const float* t = &t_[offsets_[r]];
          RayLattice lattice;
          MakeRayLattice(batch_.rays[r], box_, jitter[r], &lattice);
          state.distance.resize(n);
          state.d_weight.resize(n);
          state.widths.assign(n, box_.step * distortion_scale_);
          for (int s = 0; s < n; ++s) state.distance[s] = lattice.LatticeDistance(t[s]) * distortion_scale_;
          const float distortion = DistortionLossWithGradient(state.composite.weight.data(), state.distance.data(),
                                                              state.widths.data(), n, state.d_weight.data());
          const float d_scale = static_cast<float>(distortion_weight_) / n_rays;
          for (float& d : state.d_weight) d *= d_scale;
          distortion_sum += distortion;
          d_weight = state.d_weight.data();
        }
        CompositeRayBackward(state.raw.data() + 4 * local, static_cast<const float*>(nullptr), counts_[r],
                             background, state.composite, d_rgb, d_weight, state.d_raw.data() + 4 * local);
      }
      chunk_se[c] = se;
      chunk_distortion[c] = distortion_sum;
      if (count > 0) {
        field_.Backward(params_.data(), &state.ctx, state.d_raw.data(), state.grads.data(), &state.d_features);
        std::memcpy(&d_features_[dims * s0], state.d_features.data(), sizeof(float) * dims * count);
      }
    }
  }
  lap(&timings_.field);
  // Hash tables: each thread scatters its own levels.
  const size_t grid_params = layout_.grid().n_params();
#pragma omp parallel
  {
    const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
#pragma omp for schedule(static)
    for (size_t k = 0; k < grid_params; ++k) grads_[k] = 0.0f;
    layout_.grid().Backward(positions_.data(), total, d_features_.data(), grads_.data(), thread, n_threads);
  }
  lap(&timings_.hash_backward);
  std::fill(grads_.begin() + mlp_begin, grads_.end(), 0.0f);
  for (const ThreadState& state : threads_) {
    for (size_t k = mlp_begin; k < mlp_end; ++k) grads_[k] += state.grads[k];
  }
  lap(&timings_.reduce);

  StepStats stats;
  double se = 0;
  for (double v : chunk_se) se += v;
  stats.loss = se * inv_count;
  double distortion = 0;
  for (double v : chunk_distortion) distortion += v;
  mean_distortion_ = distortion / n_rays;
  stats.psnr = -10.0 * std::log10(stats.loss);
  stats.learning_rate = DecayedLearningRate(config_.learning_rate, config_.lrate_decay, adam_.step()) *
                        std::pow(config_.budget_decay, run_progress_);
  // The tables' gradients are finite exactly when d loss / d features is (the scatter multiplies
  // it by trilinear weights in [0, 1]), and that is the smaller buffer to check.
  stats.non_finite = NonFiniteStage(stats.loss, grads_.data() + mlp_begin, mlp_end - mlp_begin);
  if (stats.non_finite.empty()) stats.non_finite = NonFiniteStage(0.0, d_features_.data(), dims * total);
  if (!stats.non_finite.empty()) return stats;  // the parameters stay as they were
  adam_.Step(stats.learning_rate, grads_.data(), params_.data());
  lap(&timings_.adam);

  // Rays per step follow the cost of each ray: its visible samples, and half of its occluded ones
  // (those are marched, encoded and take the density MLP, but none of the rest).
  const double cost_per_ray = std::max(1.0, (total + 0.5 * (marched - total)) / n_rays);
  mean_samples_per_ray_ = static_cast<double>(marched) / n_rays;
  batch_rays_ = std::clamp(static_cast<int>(config_.batch_samples / cost_per_ray), 256, config_.max_batch_rays);
  if (adam_.step() % config_.occupancy.update_interval == 0) UpdateOccupancy();
  lap(&timings_.occupancy);
  return stats;
}

RenderedImage FastModel::Render(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                                FastRenderStats* stats) const {
  RenderedImage out(camera.width, camera.height);
  // Rays enter in tiles of 64 x 32 pixels rather than runs of 2048 pixels in rows: a tile's rays are
  // more alike, so they end at similar depths (lego, 10-minute model: 7.7 against 8.8 samples per ray,
  // 5-12 % faster frames in build/bench/render_profile). Each thread marches a pool of live rays in
  // waves and tops the pool up from the next tile whenever it falls below a tile's worth, so waves
  // stay large while each ray marches only a few samples per wave: few samples are marched past the
  // point where their ray ends.
  const int tile_width = 64, tile_height = 32, tile_rays = tile_width * tile_height;
  const int pool_rays = 2 * tile_rays;  // live rays stay below a tile's worth plus one tile
  // With the pool between one and two tiles of rays, 2-4 samples per ray and wave: fern (ndc_depth_steps
  // 128, 11 samples per ray) marched 7 % of its samples past their ray's end, against 12 % with 4.
  const int wave_samples = 8192;
  const int tiles_x = (camera.width + tile_width - 1) / tile_width;
  const int n_tiles = tiles_x * ((camera.height + tile_height - 1) / tile_height);
  const bool white = scene_->white_background;
  const float min_transmittance = config_.min_transmittance;
  std::atomic<int> next_tile{0};
#pragma omp parallel
  {
    FastField<float>::Context ctx;
    // Per pool slot.
    std::vector<Ray<float>> rays(pool_rays);
    std::vector<RayLattice> lattices(pool_rays);
    std::vector<float> transmittance(pool_rays);
    std::vector<int> next_index(pool_rays), pixel(pool_rays);
    std::vector<float> rgb(3 * pool_rays), depth(pool_rays), acc(pool_rays);
    std::vector<int> free_slots(pool_rays);
    for (int k = 0; k < pool_rays; ++k) free_slots[k] = pool_rays - 1 - k;
    std::vector<int> alive, sample_count;
    alive.reserve(pool_rays);
    std::vector<float> sample_param, sample_t, sample_delta, positions, raw, weight, colour_directions;
    std::vector<int> coloured;
    std::vector<char> ray_done;
    FastRenderStats local;
    double clock = Now();
    auto lap = [&clock](double* stage) {
      const double now = Now();
      *stage += now - clock;
      clock = now;
    };
    // Writes slot k's ray to its pixel and frees the slot.
    auto finish = [&](int k) {
      const int p = pixel[k];
      for (int ch = 0; ch < 3; ++ch) {
        const float v = white ? rgb[3 * k + ch] + (1.0f - acc[k]) : rgb[3 * k + ch];
        out.rgb.pixels[3 * p + ch] = std::clamp(v, 0.0f, 1.0f);
      }
      out.depth[p] = depth[k];
      out.opacity[p] = acc[k];
      out.disparity[p] = acc[k] > 0 ? 1.0f / std::max(1e-10f, depth[k] / acc[k]) : 0.0f;
      free_slots.push_back(k);
    };
    int tile = 0;
    while (true) {
      while (static_cast<int>(alive.size()) < tile_rays && (tile = next_tile.fetch_add(1)) < n_tiles) {
        const int x0 = tile % tiles_x * tile_width, y0 = tile / tiles_x * tile_height;
        for (int y = y0; y < std::min(camera.height, y0 + tile_height); ++y) {
          for (int x = x0; x < std::min(camera.width, x0 + tile_width); ++x) {
            const int k = free_slots.back();
            free_slots.pop_back();
            pixel[k] = y * camera.width + x;
            rays[k] = CastRay<float>(CameraRay(camera, world_from_cam, x, y, scene_->space));
            transmittance[k] = 1.0f;
            rgb[3 * k] = rgb[3 * k + 1] = rgb[3 * k + 2] = depth[k] = acc[k] = 0.0f;
            if (!MakeRayLattice(rays[k], box_, 0.5f, &lattices[k])) {
              finish(k);
              continue;
            }
            next_index[k] = 0;
            alive.push_back(k);
            ++local.rays;
          }
        }
      }
      if (alive.empty()) break;
      // One wave: each live ray marches a few samples, the field runs on all of them at once, then
      // each ray composites its samples front to back and ends when it is opaque.
      const int per_ray = std::clamp(wave_samples / static_cast<int>(alive.size()), 2, 64);
      sample_param.resize(alive.size() * per_ray);
      sample_count.resize(alive.size());
      size_t n_samples = 0;
      for (size_t a = 0; a < alive.size(); ++a) {
        const int k = alive[a];
        sample_count[a] = MarchSegment(rays[k], lattices[k], &next_index[k], box_, occupancy_, per_ray,
                                       &sample_param[n_samples]);
        n_samples += sample_count[a];
      }
      sample_t.resize(n_samples);
      sample_delta.resize(n_samples);
      positions.resize(3 * n_samples);
      raw.resize(4 * n_samples);
      weight.resize(n_samples);
      size_t i = 0;
      for (size_t a = 0; a < alive.size(); ++a) {
        const Ray<float>& ray = rays[alive[a]];
        const RayLattice& lattice = lattices[alive[a]];
        for (int s = 0; s < sample_count[a]; ++s, ++i) {
          sample_t[i] = lattice.T(sample_param[i]);
          if (lattice.contracted && sample_param[i] > lattice.inner) ++local.outer_samples;
          sample_delta[i] = lattice.Delta(sample_param[i]);
          SamplePosition(ray, sample_t[i], box_, &positions[3 * i]);
        }
      }
      lap(&local.march_seconds);
      if (n_samples > 0) field_.Forward(params_.data(), positions.data(), nullptr, n_samples, &ctx, raw.data());
      local.samples += n_samples;
      lap(&local.field_seconds);
      // Densities first: each ray composites its samples' opacity front to back and ends when it is
      // opaque; only the samples whose weight is not negligible get a colour.
      coloured.clear();
      colour_directions.clear();
      ray_done.resize(alive.size());
      i = 0;
      for (size_t a = 0; a < alive.size(); ++a) {
        const int k = alive[a];
        bool done = sample_count[a] == 0;
        for (int s = 0; s < sample_count[a]; ++s, ++i) {
          weight[i] = 0.0f;
          if (done) continue;
          ++local.composited;
          float alpha;
          AlphaFromDensity{sample_delta[i]}(&raw[4 * i + 3], &alpha);
          const float step_in[2] = {transmittance[k], alpha};
          float step_out[2];
          CompositeStep()(step_in, step_out);
          weight[i] = step_out[0];
          if (step_out[0] >= kMinColourWeight) {
            coloured.push_back(static_cast<int>(i));
            colour_directions.insert(colour_directions.end(), rays[k].viewdir, rays[k].viewdir + 3);
          }
          depth[k] += step_out[0] * sample_t[i];
          acc[k] += step_out[0];
          transmittance[k] = step_out[1];
          if (transmittance[k] < min_transmittance) done = true;
        }
        ray_done[a] = done;
      }
      lap(&local.composite_seconds);
      if (!coloured.empty()) {
        field_.ForwardColourOf(params_.data(), colour_directions.data(), coloured.data(), coloured.size(), &ctx,
                               raw.data());
      }
      local.coloured += coloured.size();
      lap(&local.field_seconds);
      i = 0;
      size_t next_coloured = 0, next_alive = 0;
      for (size_t a = 0; a < alive.size(); ++a) {
        const int k = alive[a];
        const size_t end = i + sample_count[a];
        for (; next_coloured < coloured.size() && static_cast<size_t>(coloured[next_coloured]) < end; ++next_coloured) {
          const int c = coloured[next_coloured];
          for (int ch = 0; ch < 3; ++ch) {
            float colour;
            Sigmoid()(&raw[4 * c + ch], &colour);
            rgb[3 * k + ch] += weight[c] * colour;
          }
        }
        i = end;
        if (ray_done[a]) {
          finish(k);
        } else {
          alive[next_alive++] = k;
        }
      }
      alive.resize(next_alive);
      lap(&local.composite_seconds);
    }
    if (stats) {
#pragma omp critical
      {
        stats->march_seconds += local.march_seconds;
        stats->field_seconds += local.field_seconds;
        stats->composite_seconds += local.composite_seconds;
        stats->samples += local.samples;
        stats->composited += local.composited;
        stats->coloured += local.coloured;
        stats->rays += local.rays;
        stats->outer_samples += local.outer_samples;
      }
    }
  }
  return out;
}

void FastModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params.assign(params_.begin(), params_.end());
  checkpoint->adam_m.assign(adam_.first_moment().begin(), adam_.first_moment().end());
  checkpoint->adam_v.assign(adam_.second_moment().begin(), adam_.second_moment().end());
  checkpoint->step = adam_.step();
  checkpoint->extra = occupancy_.density();
}

void FastModel::LoadState(const Checkpoint& checkpoint) {
  CheckInput(checkpoint.params.size() == params_.size(), "checkpoint", "has ", checkpoint.params.size(),
             " parameters but the fast model configured here has ", params_.size());
  CheckInput(checkpoint.extra.size() == occupancy_.density().size(), "checkpoint",
             "occupancy grid size does not match the configuration");
  CheckInput(checkpoint.adam_m.size() == params_.size() && checkpoint.adam_v.size() == params_.size(),
             "checkpoint", "optimiser state does not match the parameters");
  params_.assign(checkpoint.params.begin(), checkpoint.params.end());
  adam_.first_moment().assign(checkpoint.adam_m.begin(), checkpoint.adam_m.end());
  adam_.second_moment().assign(checkpoint.adam_v.begin(), checkpoint.adam_v.end());
  adam_.set_step(checkpoint.step);
  occupancy_.density() = checkpoint.extra;
  occupancy_.RefreshOccupancy();
}

std::string FastModel::Describe() const {
  std::ostringstream out;
  out << "fast field: " << layout_.n_params() << " parameters (" << layout_.grid().n_params()
      << " in hash tables), " << batch_rays_ << " rays/step, " << mean_samples_per_ray_
      << " samples/ray (" << 100.0 * last_occluded_fraction_ << "% behind opaque), occupancy "
      << 100.0 * occupancy_.OccupiedFraction() << "%";
  if (TrainsOnRandomBackgrounds()) {
    out << ", trained on random backgrounds";
  }
  if (distortion_weight_ > 0) {
    out << ", distortion loss x" << distortion_weight_ << " (last step's mean " << mean_distortion_ << ")";
  }
  return out.str();
}

}  // namespace nerf
