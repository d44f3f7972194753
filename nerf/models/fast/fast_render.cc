// FastModel::Render: each thread marches a pool of live rays in waves.
//
// Rays enter in tiles of 64 x 32 pixels rather than runs of pixels in rows: a tile's rays are more
// alike, so they end at similar depths. The pool is topped up from the next tile whenever it falls
// below a tile's worth, so waves stay large while each ray marches only a few samples per wave,
// and few samples are marched past the point where their ray ends. A wave: march -> densities of
// all its samples -> front-to-back opacity per ray (ending rays that are opaque) -> colours of the
// samples whose weight is worth one -> add them to their pixels.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <vector>

#include "nerf/core/batch_kernels.h"
#include "nerf/core/kernels.h"
#include "nerf/models/fast/fast_model.h"

namespace nerf {
namespace {

constexpr int kTileWidth = 64, kTileHeight = 32, kTileRays = kTileWidth * kTileHeight;
constexpr int kPoolRays = 2 * kTileRays;  // live rays stay below a tile's worth plus one tile
// With the pool between one and two tiles of rays, 2-4 samples per ray and wave (fewer per wave
// march fewer samples past their ray's end).
constexpr int kWaveSamples = 8192;

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// The image's tiles, handed out to threads in order.
class TileQueue {
 public:
  explicit TileQueue(const PinholeCamera& camera)
      : width_(camera.width),
        height_(camera.height),
        tiles_x_((camera.width + kTileWidth - 1) / kTileWidth),
        n_tiles_(tiles_x_ * ((camera.height + kTileHeight - 1) / kTileHeight)) {}
  // The pixel indices of the next tile into *pixels; false when none is left.
  bool Next(std::vector<int>* pixels) {
    const int tile = next_.fetch_add(1);
    if (tile >= n_tiles_) return false;
    const int x0 = tile % tiles_x_ * kTileWidth, y0 = tile / tiles_x_ * kTileHeight;
    pixels->clear();
    for (int y = y0; y < std::min(height_, y0 + kTileHeight); ++y) {
      for (int x = x0; x < std::min(width_, x0 + kTileWidth); ++x) pixels->push_back(y * width_ + x);
    }
    return true;
  }

 private:
  const int width_, height_, tiles_x_, n_tiles_;
  std::atomic<int> next_{0};
};

// What rendering needs of the model.
struct RenderInputs {
  const FastField<float>& field;
  const float* params;
  const SamplingBox& box;
  const OccupancyGrid& occupancy;
  const RaySpace& space;
  float min_transmittance;
  float max_skipped_colour_weight;
  bool white_background;
};

// One thread's pool of live rays.
class RayPool {
 public:
  RayPool(const RenderInputs& in, const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
          RenderedImage* out)
      : in_(in), camera_(camera), world_from_cam_(world_from_cam), out_(out) {
    rays_.resize(kPoolRays);
    lattices_.resize(kPoolRays);
    transmittance_.resize(kPoolRays);
    skipped_weight_.resize(kPoolRays);
    next_index_.resize(kPoolRays);
    pixel_.resize(kPoolRays);
    rgb_.resize(3 * kPoolRays);
    depth_.resize(kPoolRays);
    acc_.resize(kPoolRays);
    for (int k = 0; k < kPoolRays; ++k) free_slots_.push_back(kPoolRays - 1 - k);
    alive_.reserve(kPoolRays);
  }

  // Tops the pool up from the queue; false when no ray is left to march.
  bool Refill(TileQueue* tiles) {
    while (static_cast<int>(alive_.size()) < kTileRays && tiles->Next(&tile_pixels_)) {
      for (int p : tile_pixels_) Start(p);
    }
    return !alive_.empty();
  }

  // One wave over the live rays.
  void Wave() {
    clock_ = Now();
    const size_t n_samples = March();
    Lap(&stats_.march_seconds);
    if (n_samples > 0) {
      in_.field.Forward(in_.params, positions_.data(), nullptr, n_samples, &ctx_, raw_.data(), FieldPass::kInference);
    }
    stats_.samples += n_samples;
    Lap(&stats_.field_seconds);
    CompositeOpacity();
    Lap(&stats_.composite_seconds);
    if (!coloured_.empty()) {
      in_.field.ForwardColourOf(in_.params, colour_directions_.data(), coloured_.data(), coloured_.size(), &ctx_,
                                raw_.data());
    }
    stats_.coloured += coloured_.size();
    Lap(&stats_.field_seconds);
    AddColoursAndRetire();
    Lap(&stats_.composite_seconds);
  }

  const FastRenderStats& stats() const { return stats_; }

 private:
  void Lap(double* stage) {
    const double now = Now();
    *stage += now - clock_;
    clock_ = now;
  }

  // Pixel p's ray takes a free slot (or is written at once if it misses the sampling box).
  void Start(int p) {
    const int k = free_slots_.back();
    free_slots_.pop_back();
    pixel_[k] = p;
    rays_[k] = CastRay<float>(CameraRay(camera_, world_from_cam_, p % camera_.width, p / camera_.width, in_.space));
    transmittance_[k] = 1.0f;
    skipped_weight_[k] = 0.0f;
    rgb_[3 * k] = rgb_[3 * k + 1] = rgb_[3 * k + 2] = depth_[k] = acc_[k] = 0.0f;
    if (!MakeRayLattice(rays_[k], in_.box, 0.5f, &lattices_[k])) {
      Finish(k);
      return;
    }
    next_index_[k] = 0;
    alive_.push_back(k);
    ++stats_.rays;
  }

  // Writes slot k's ray to its pixel and frees the slot.
  void Finish(int k) {
    const int p = pixel_[k];
    for (int ch = 0; ch < 3; ++ch) {
      const float v = in_.white_background ? rgb_[3 * k + ch] + (1.0f - acc_[k]) : rgb_[3 * k + ch];
      out_->rgb.pixels[3 * p + ch] = std::clamp(v, 0.0f, 1.0f);
    }
    out_->depth[p] = depth_[k];
    out_->opacity[p] = acc_[k];
    out_->disparity[p] = acc_[k] > 0 ? 1.0f / std::max(1e-10f, depth_[k] / acc_[k]) : 0.0f;
    free_slots_.push_back(k);
  }

  // A few samples of each live ray: their parameters, lengths and grid positions. Returns the count.
  size_t March() {
    const int per_ray = std::clamp(kWaveSamples / static_cast<int>(alive_.size()), 2, 64);
    sample_param_.resize(alive_.size() * per_ray);
    sample_count_.resize(alive_.size());
    MarchSegments(rays_.data(), lattices_.data(), alive_.data(), static_cast<int>(alive_.size()), next_index_.data(),
                  in_.box, in_.occupancy, per_ray, sample_param_.data(), sample_count_.data());
    size_t n_samples = 0;
    for (size_t a = 0; a < alive_.size(); ++a) n_samples += sample_count_[a];
    sample_t_.resize(n_samples);
    sample_delta_.resize(n_samples);
    positions_.resize(3 * n_samples);
    raw_.resize(4 * n_samples);
    weight_.resize(n_samples);
    size_t i = 0;
    for (size_t a = 0; a < alive_.size(); ++a) {
      const Ray<float>& ray = rays_[alive_[a]];
      const RayLattice& lattice = lattices_[alive_[a]];
      const float* params = &sample_param_[a * per_ray];  // ray a's row
      for (int s = 0; s < sample_count_[a]; ++s, ++i) {
        sample_t_[i] = lattice.T(params[s]);
        if (lattice.contracted && params[s] > lattice.inner) ++stats_.outer_samples;
        sample_delta_[i] = lattice.Delta(params[s]);
        SamplePosition(ray, sample_t_[i], in_.box, &positions_[3 * i]);
      }
    }
    return n_samples;
  }

  // Each ray composites its samples' opacity front to back (weights, depth, opacity) and ends when
  // it is opaque. A sample is listed for a colour unless the ray's skipped weight, with its own,
  // stays within max_skipped_colour_weight: what the skipped colours leave out of a pixel is bounded.
  void CompositeOpacity() {
    coloured_.clear();
    colour_directions_.clear();
    ray_done_.resize(alive_.size());
    // All the wave's opacities first, vectorised; the front-to-back pass below is serial per ray.
    const size_t n_samples = sample_t_.size();
    alpha_.resize(n_samples);
    if (n_samples > 0) AlphasFromDensities(raw_.data() + 3, 4, sample_delta_.data(), n_samples, alpha_.data());
    size_t i = 0;
    for (size_t a = 0; a < alive_.size(); ++a) {
      const int k = alive_[a];
      bool done = sample_count_[a] == 0;
      for (int s = 0; s < sample_count_[a]; ++s, ++i) {
        weight_[i] = 0.0f;
        if (done) continue;
        ++stats_.composited;
        const float step_in[2] = {transmittance_[k], alpha_[i]};
        float step_out[2];  // weight, transmittance past the sample
        CompositeStep()(step_in, step_out);
        const float weight = step_out[0];
        weight_[i] = weight;
        if (skipped_weight_[k] + weight <= in_.max_skipped_colour_weight) {
          skipped_weight_[k] += weight;
        } else {
          coloured_.push_back(static_cast<int>(i));
          colour_directions_.insert(colour_directions_.end(), rays_[k].viewdir, rays_[k].viewdir + 3);
        }
        depth_[k] += weight * sample_t_[i];
        acc_[k] += weight;
        transmittance_[k] = step_out[1];
        if (transmittance_[k] < in_.min_transmittance) done = true;
      }
      ray_done_[a] = done;
    }
  }

  // Adds the coloured samples to their rays, then writes the rays that ended to their pixels.
  void AddColoursAndRetire() {
    colours_.resize(3 * coloured_.size());
    for (size_t j = 0; j < coloured_.size(); ++j) {
      for (int ch = 0; ch < 3; ++ch) colours_[3 * j + ch] = raw_[4 * coloured_[j] + ch];
    }
    Sigmoids(colours_.data(), colours_.size(), colours_.data());
    size_t i = 0, next_coloured = 0, next_alive = 0;
    for (size_t a = 0; a < alive_.size(); ++a) {
      const int k = alive_[a];
      const size_t end = i + sample_count_[a];
      for (; next_coloured < coloured_.size() && static_cast<size_t>(coloured_[next_coloured]) < end; ++next_coloured) {
        const int c = coloured_[next_coloured];
        for (int ch = 0; ch < 3; ++ch) rgb_[3 * k + ch] += weight_[c] * colours_[3 * next_coloured + ch];
      }
      i = end;
      if (ray_done_[a]) {
        Finish(k);
      } else {
        alive_[next_alive++] = k;
      }
    }
    alive_.resize(next_alive);
  }

  const RenderInputs& in_;
  const PinholeCamera& camera_;
  const Eigen::Matrix4d& world_from_cam_;
  RenderedImage* out_;
  FastField<float>::Context ctx_;
  // Per pool slot.
  std::vector<Ray<float>> rays_;
  std::vector<RayLattice> lattices_;
  std::vector<float> transmittance_, skipped_weight_, rgb_, depth_, acc_;
  std::vector<int> next_index_, pixel_, free_slots_;
  // Per wave: the live slots, their sample counts, and per sample.
  std::vector<int> alive_, sample_count_, tile_pixels_, coloured_;
  std::vector<char> ray_done_;
  std::vector<float> sample_param_, sample_t_, sample_delta_, positions_, raw_, alpha_, weight_, colour_directions_,
      colours_;
  FastRenderStats stats_;
  double clock_ = 0;
};

void AddStats(const FastRenderStats& from, FastRenderStats* to) {
  to->march_seconds += from.march_seconds;
  to->field_seconds += from.field_seconds;
  to->composite_seconds += from.composite_seconds;
  to->samples += from.samples;
  to->composited += from.composited;
  to->coloured += from.coloured;
  to->rays += from.rays;
  to->outer_samples += from.outer_samples;
}

}  // namespace

double FastModel::RenderOccupancyPoints() const { return render_grid_.PointsToBake(sampler_.occupancy()); }

bool FastModel::PrepareForRendering() const {
  // In the grid's batches on every thread, each with its own workspace.
  return render_grid_.Bake(sampler_.occupancy(), [this](const float* unit, size_t n, float* out) {
    FastField<float>::Context ctx;
    std::vector<float> raw;
    DensitiesAt(unit, n, &ctx, &raw, out);
  });
}

bool FastModel::VolumeDensityAt(const float* points, size_t n, float* density) const {
  const OccupancyGrid& grid = RenderOccupancy();
  const SamplingBox& box = sampler_.box();
  const int resolution = grid.config().resolution;
  const size_t chunk = 4096;
  const int64_t n_chunks = static_cast<int64_t>((n + chunk - 1) / chunk);
#pragma omp parallel
  {
    FastField<float>::Context ctx;
    std::vector<float> raw, unit;
    std::vector<size_t> inside;
#pragma omp for schedule(dynamic)
    for (int64_t c = 0; c < n_chunks; ++c) {
      const size_t first = c * chunk, count = std::min(chunk, n - first);
      unit.clear();
      inside.clear();
      for (size_t k = first; k < first + count; ++k) {
        density[k] = 0;
        float p[3] = {points[3 * k], points[3 * k + 1], points[3 * k + 2]}, u[3];
        if (box.contracted) {
          const float x[3] = {p[0], p[1], p[2]};
          ContractPoint()(x, p);
        }
        bool in_box = true;
        int cell[3];
        for (int a = 0; a < 3; ++a) {
          u[a] = (p[a] - box.min[a]) / (box.max[a] - box.min[a]);
          in_box = in_box && u[a] >= 0 && u[a] < 1;
          cell[a] = std::min(resolution - 1, static_cast<int>(u[a] * resolution));
        }
        if (!in_box || !grid.OccupiedCell(cell[0], cell[1], cell[2])) continue;
        unit.insert(unit.end(), u, u + 3);
        inside.push_back(k);
      }
      if (inside.empty()) continue;
      std::vector<float> inside_density(inside.size());
      DensitiesAt(unit.data(), inside.size(), &ctx, &raw, inside_density.data());
      for (size_t k = 0; k < inside.size(); ++k) density[inside[k]] = inside_density[k];
    }
  }
  return true;
}

const OccupancyGrid& FastModel::RenderOccupancy() const { return render_grid_.GridOr(sampler_.occupancy()); }

RenderedImage FastModel::Render(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam,
                                FastRenderStats* stats) const {
  RenderedImage out(camera.width, camera.height);
  // With camera refinement, every camera has the focal scale the training views learned.
  const PinholeCamera used = cameras_ ? CorrectedCamera(camera, cameras_->corrections().focal_log_scale()) : camera;
  const RenderInputs inputs{field_.net,
                            params_.data(),
                            sampler_.box(),
                            RenderOccupancy(),
                            scene_->space,
                            static_cast<float>(config_.min_transmittance),
                            static_cast<float>(config_.max_skipped_colour_weight),
                            scene_->white_background};
  TileQueue tiles(used);
#pragma omp parallel
  {
    RayPool pool(inputs, used, world_from_cam, &out);
    while (pool.Refill(&tiles)) pool.Wave();
    if (stats) {
#pragma omp critical
      AddStats(pool.stats(), stats);
    }
  }
  return out;
}

}  // namespace nerf
