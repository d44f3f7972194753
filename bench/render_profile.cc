// Profiles fast-model rendering from a checkpoint: seconds per frame, field evaluations per ray,
// and where a frame's time goes. Usage:
//   render_profile CHECKPOINT [n_views] [data_dir]
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "bench/roofline.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/seed/render_image.h"
#include "pipeline/session.h"
#include "util/huge_page_malloc.h"

namespace {

// Each cell of a res^3 grid (x fastest) takes the largest value within k cells along every axis.
std::vector<float> Dilated(const std::vector<float>& grid, int k) {
  const int r = static_cast<int>(std::lround(std::cbrt(static_cast<double>(grid.size()))));
  auto at = [r](int x, int y, int z) { return (static_cast<size_t>(z) * r + y) * r + x; };
  std::vector<float> out(grid.size(), 0.0f);
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        float m = 0.0f;
        for (int c = std::max(0, z - k); c <= std::min(r - 1, z + k); ++c) {
          for (int b = std::max(0, y - k); b <= std::min(r - 1, y + k); ++b) {
            for (int a = std::max(0, x - k); a <= std::min(r - 1, x + k); ++a) {
              m = std::max(m, grid[at(a, b, c)]);
            }
          }
        }
        out[at(x, y, z)] = m;
      }
    }
  }
  return out;
}

// Experiments on the configuration: MIN_T overrides the early-termination transmittance, MIN_W the
// skipped colour weight per ray, RENDER_FACTOR, RENDER_POINTS and RENDER_MAX_POINTS the rendering grid's refinement,
// OUTER the contracted lattice's outer coarsening (fast.outer_lattice_scale), BF16=0/1 the MLP products
// (nerf/networks/dense_kernels.h), NDC_STEPS the NDC depth steps, OCC_ALPHA the occupancy grid's opacity
// threshold.
void ApplyConfigExperiments(nerf::PipelineConfig* config) {
  if (const char* v = std::getenv("MIN_T")) config->fast.min_transmittance = std::stod(v);
  if (const char* v = std::getenv("MIN_W")) config->fast.max_skipped_colour_weight = std::stod(v);
  if (const char* v = std::getenv("RENDER_FACTOR")) config->fast.render_occupancy_factor = std::stoi(v);
  if (const char* v = std::getenv("RENDER_POINTS")) config->fast.render_occupancy_points = std::stoi(v);
  if (const char* v = std::getenv("RENDER_MAX_POINTS")) config->fast.render_occupancy_max_points = std::stod(v);
  if (const char* v = std::getenv("BF16")) config->fast.field.mlp_precision = std::stoi(v) != 0 ? "bf16" : "fp32";
  if (const char* v = std::getenv("NDC_STEPS")) config->fast.ndc_depth_steps = std::stoi(v);
  if (const char* v = std::getenv("OCC_ALPHA")) config->fast.occupancy.opacity_threshold = std::stod(v);
  if (const char* v = std::getenv("OUTER")) config->fast.outer_lattice_scale = std::stod(v);
}

// Experiments on the checkpoint's occupancy densities: PRUNE_ALPHA empties the cells whose density
// gives a step less opacity than that, OCC_DILATE=k gives each cell the largest density within k
// cells, OCCUPY_ALL=1 occupies every cell (what the grid's skipping costs in PSNR).
// The checkpoint's occupancy densities: the sampler's value, or a version 1 or 2 file's model state
// (which starts with them).
const char* OccupancyDensityKey(const nerf::Checkpoint& checkpoint) {
  return checkpoint.Has("sampler.occupancy_density") ? "sampler.occupancy_density"
                                                      : nerf::Checkpoint::LegacyKeys::kExtra;
}

nerf::Checkpoint WithOccupancyExperiments(const nerf::Checkpoint& checkpoint, double step) {
  const char* key = OccupancyDensityKey(checkpoint);
  std::vector<float> density = checkpoint.Tensor(key);
  if (const char* v = std::getenv("PRUNE_ALPHA")) {
    const double threshold = -std::log1p(-std::stod(v)) / step;
    for (float& d : density) d = d > threshold ? d : 0.0f;
  }
  if (const char* v = std::getenv("OCC_DILATE")) density = Dilated(checkpoint.Tensor(key), std::stoi(v));
  if (std::getenv("OCCUPY_ALL")) {
    for (float& d : density) d = 1e6f;
  }
  nerf::Checkpoint pruned = checkpoint;
  pruned.SetTensor(key, checkpoint.values().at(key).shape, std::move(density));
  return pruned;
}

void PrintOccupancyDensities(const std::vector<float>& density, double step) {
  double mean = 0;
  for (float d : density) mean += d;
  mean /= density.size();
  std::printf("occupancy densities: mean %.3g; cells with alpha(step) above", mean);
  for (double alpha : {1e-4, 1e-3, 1e-2, 3e-2, 1e-1}) {
    const double threshold = -std::log1p(-alpha) / step;
    size_t n = 0;
    for (float d : density) n += d > threshold;
    std::printf("  %.0e: %.2f%%", alpha, 100.0 * n / density.size());
  }
  std::printf("\n");
  const int r = static_cast<int>(std::lround(std::cbrt(static_cast<double>(density.size()))));
  const double threshold = -std::log1p(-0.01) / step;
  std::printf("cells above alpha 0.01 by z slab (of 8):");
  for (int slab = 0; slab < 8; ++slab) {
    size_t n = 0, total = 0;
    for (int z = slab * r / 8; z < (slab + 1) * r / 8; ++z) {
      for (size_t k = 0; k < static_cast<size_t>(r) * r; ++k, ++total) n += density[z * r * r + k] > threshold;
    }
    std::printf(" %.1f%%", 100.0 * n / total);
  }
  std::printf("\n");
}

// The field's work per frame (the hash encoding and the density MLP of every sample, the colour MLP
// of the coloured ones) against the time it would take at the probes' rates.
std::vector<nerf::RooflineRow> RenderRoofline(const nerf::FastModel& fast, const nerf::FastRenderStats& stats, int n) {
  const nerf::FastFieldLayout& layout = fast.layout();
  const auto density = nerf::LayerShapes(layout.density().widths()), colour = nerf::LayerShapes(layout.colour().widths());
  const int threads = omp_get_max_threads();
  const double lookups = stats.samples / n * layout.grid().config().levels * 8;
  const double density_flops = stats.samples / n * nerf::DenseForwardFlops(density);
  const double colour_flops = stats.coloured / n * nerf::DenseForwardFlops(colour);
  // Thread-seconds at the probes' rates: the probes run on every thread, so their per-thread rate
  // is the rate over the threads.
  // Lookups at the rate of a cache-resident table: the grid's coarse levels are small and a cell's
  // corners share cache lines, so a uniform probe over the whole table would bound it from below.
  const bool bf16 = nerf::MlpPrecision(layout.config()) == nerf::DensePrecision::kBf16;
  const nerf::DenseLimit density_limit = nerf::DenseProductLimit(density, bf16),
                         colour_limit = nerf::DenseProductLimit(colour, bf16);
  const double bound = threads * (lookups / nerf::GatherProbeRate(1 << 20) +
                                  density_flops / (density_limit.gflops * 1e9) +
                                  colour_flops / (colour_limit.gflops * 1e9));
  std::vector<nerf::RooflineRow> rows;
  rows.push_back({"march", stats.march_seconds / n, nerf::StrCat(std::round(stats.samples / n / 1e5) / 10, " M samples"),
                  stats.samples / stats.march_seconds / 1e6, 0, "M samples/thread-s", ""});
  nerf::RooflineRow field{"field", stats.field_seconds / n,
                          nerf::StrCat(std::round(lookups / 1e7) / 100, " G lookups + ",
                                       std::round((density_flops + colour_flops) / 1e7) / 100, " G FLOP"),
                          0, 0, "", nerf::StrCat("random gather from a cache-resident table; ", density_limit.name)};
  field.bound_seconds = bound;
  rows.push_back(field);
  rows.push_back({"composite", stats.composite_seconds / n, nerf::StrCat(std::round(stats.composited / n / 1e5) / 10, " M samples"),
                  stats.composited / stats.composite_seconds / 1e6, 0, "M samples/thread-s", ""});
  return rows;
}

// Renders the first n_views held-out views, printing each one's opacity and then the totals.
void ProfileViews(const nerf::FastModel& fast, const nerf::PreparedScene& scene, int n_views,
                  nerf::FastRenderStats* stats) {
  const std::vector<int> views = scene.ViewsInSplit(nerf::Split::kTest);
  double mse = 0, seconds = 0;
  int n = 0;
  for (; n < n_views && n < static_cast<int>(views.size()); ++n) {
    const nerf::PreparedView& view = scene.views[views[n]];
    const auto start = std::chrono::steady_clock::now();
    const nerf::RenderedImage image = fast.Render(view.camera, view.world_from_cam, stats);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    mse += nerf::MeanSquaredError(image.rgb, view.rgb);
    double acc = 0;
    size_t opaque = 0;
    for (float a : image.opacity) {
      acc += a;
      opaque += a > 0.99f;
    }
    std::printf("view %d: mean opacity %.3f, %.1f%% of pixels above 0.99\n", n, acc / image.opacity.size(),
                100.0 * opaque / image.opacity.size());
  }
  // The PSNR of the views' mean MSE: `nerf eval --json`'s psnr_of_mean_mse (its psnr is the mean of
  // the views' PSNRs).
  std::printf(
      "%d views: PSNR of the mean MSE %.2f dB, %.3f s per frame; %.1f samples per ray entering the box "
      "(%.2f M per frame, %.1f %% composited before their ray ended, %.1f %% coloured); thread-seconds per frame: "
      "march %.3f field %.3f composite %.3f\n",
      n, nerf::Psnr(mse / n), seconds / n, stats->samples / stats->rays, stats->samples / n / 1e6,
      100.0 * stats->composited / stats->samples, 100.0 * stats->coloured / stats->samples, stats->march_seconds / n,
      stats->field_seconds / n, stats->composite_seconds / n);
  std::printf("\nRoofline per frame, in thread-seconds (probes run now, on %d threads):\n%s\n", omp_get_max_threads(),
              nerf::RooflineTable(RenderRoofline(fast, *stats, n)).c_str());
}

// Contracted space: samples beyond the unit cube, and occupied cells inside it (the middle half of
// each axis) and beyond it.
void PrintContractedStats(const nerf::FastModel& fast, const nerf::FastRenderStats& stats) {
  const int r = fast.occupancy().config().resolution;
  size_t inner = 0, inner_occupied = 0, outer_occupied = 0;
  for (int z = 0; z < r; ++z) {
    for (int y = 0; y < r; ++y) {
      for (int x = 0; x < r; ++x) {
        const bool in = x >= r / 4 && x < 3 * r / 4 && y >= r / 4 && y < 3 * r / 4 && z >= r / 4 && z < 3 * r / 4;
        const bool occupied = fast.occupancy().OccupiedCell(x, y, z);
        inner += in;
        (in ? inner_occupied : outer_occupied) += occupied;
      }
    }
  }
  const size_t total = static_cast<size_t>(r) * r * r;
  std::printf("contracted: %.1f %% of samples beyond the unit cube; occupied cells: %.1f %% inside it, %.1f %% beyond\n",
              100.0 * stats.outer_samples / stats.samples, 100.0 * inner_occupied / inner,
              100.0 * outer_occupied / (total - inner));
}

}  // namespace

int main(int argc, char** argv) {
  nerf::ReexecWithHugePageMalloc(argv);  // as the nerf command does
  if (argc < 2) {
    std::cerr << "usage: render_profile CHECKPOINT [n_views] [data_dir]\n";
    return 2;
  }
  const nerf::Checkpoint checkpoint = nerf::LoadCheckpoint(argv[1]);
  const nerf::CheckpointInfo info = nerf::ParseCheckpointMetadata(checkpoint, argv[1]);
  const int n_views = argc > 2 ? std::stoi(argv[2]) : 3;
  const std::string data_dir = argc > 3 ? argv[3] : info.data_dir;
  const nerf::LoadedScene loaded = nerf::LoadSceneForTraining(data_dir, info.config, true);
  nerf::PipelineConfig config = info.ConfigFor(loaded.prepared);
  ApplyConfigExperiments(&config);
  std::unique_ptr<nerf::TrainableModel> model = nerf::MakeModel(config, &loaded.prepared);
  const auto* fast = dynamic_cast<const nerf::FastModel*>(model.get());
  if (!fast) {
    std::cerr << "render_profile: not a fast-model checkpoint\n";
    return 2;
  }
  model->LoadState(WithOccupancyExperiments(checkpoint, fast->box().step));
  const auto bake_start = std::chrono::steady_clock::now();
  fast->PrepareForRendering();
  std::printf("%s\nPrepareForRendering: %.2f s\n", fast->Describe().c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - bake_start).count());
  PrintOccupancyDensities(checkpoint.Tensor(OccupancyDensityKey(checkpoint)), fast->box().step);
  nerf::FastRenderStats stats;
  ProfileViews(*fast, loaded.prepared, n_views, &stats);
  if (fast->box().contracted) PrintContractedStats(*fast, stats);
  return 0;
}
