// Profiles the fast model's training step on a Blender or LLFF scene: per-stage wall time, samples
// per second, held-out PSNR, and each stage's rate beside the machine's limit for its kind of work
// (bench/roofline.h). Usage:
//   fast_profile SCENE_DIR STEPS [half_res|downsample] [n_test_views]
// The field is the one `nerf train` trains on the scene (its presets applied: pipeline/config.h).
// Environment overrides for experiments: LOG2T (table size), COLOUR_LAYERS (colour MLP hidden
// layers), BATCH (samples per step), DISTORTION (distortion-loss weight), BF16=0/1 (MLP products,
// nerf/networks/dense_kernels.h), REFINE (camera refinement), NDC_STEPS (NDC depth steps),
// ERROR_SAMPLING (share of rays from the error map).
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "bench/roofline.h"
#include "datasets/scene_loader.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/networks/dense_kernels.h"
#include "nerf/optim/adam.h"
#include "pipeline/config.h"
#include "pipeline/presets.h"
#include "util/huge_page_malloc.h"

namespace {

constexpr size_t kCachedTableBytes = 1 << 20;

std::string Giga(double x, const char* what) { return nerf::StrCat(x / 1e9 < 10 ? std::round(x / 1e8) / 10 : std::round(x / 1e9), " G ", what); }

// Each stage's work from the counts of the run, beside the probe of that kind of work. The MLPs'
// reverse pass is counted as twice their forward (input and weight gradients).
std::vector<nerf::RooflineRow> TrainingRoofline(const nerf::FastModel& model, int steps) {
  const nerf::FastStepTimings& t = model.timings();
  const nerf::FastFieldLayout& layout = model.layout();
  const auto density = nerf::LayerShapes(layout.density().widths()), colour = nerf::LayerShapes(layout.colour().widths());
  auto both = density;
  both.insert(both.end(), colour.begin(), colour.end());
  const double marched = t.samples, evaluated = t.evaluated, kept = t.samples - t.occluded;
  const double levels = layout.grid().config().levels;
  const size_t table_bytes = layout.grid().n_params() * sizeof(float);
  const bool bf16 = nerf::MlpPrecision(layout.config()) == nerf::DensePrecision::kBf16;
  const nerf::DenseLimit limit_density = nerf::DenseProductLimit(density, bf16),
                         limit_both = nerf::DenseProductLimit(both, bf16);
  const double gemm_peak = nerf::GemmProbeGflops({{1024, 1024}}, 1024);
  // The grid's coarse levels are small and dense and a cell's corners share cache lines, so its
  // lookups run between a uniform random probe over the whole table (the floor, printed) and the
  // same probe on a cache-resident table (the limit in the table).
  const double gather = nerf::GatherProbeRate(kCachedTableBytes), scatter = nerf::ScatterProbeRate(kCachedTableBytes);
  // Adam reads every gradient, and reads and writes parameter, m and v of every block (Adam::kBlock
  // entries) but the tables' blocks whose gradients are all 0 (the last step's count stands for
  // every step's).
  const nerf::FloatBuffer& grads = model.last_gradient();
  const size_t grid_params = layout.grid().n_params();
  size_t updated = grads.size() - grid_params;
  for (size_t begin = 0; begin < grid_params; begin += nerf::Adam::kBlock) {
    const size_t end = std::min(grid_params, begin + nerf::Adam::kBlock);
    if (std::any_of(grads.begin() + begin, grads.begin() + end, [](float g) { return g != 0.0f; }))
      updated += end - begin;
  }
  const double adam_bytes = steps * (4.0 * grads.size() + 24.0 * updated);
  const double stream = nerf::StreamProbeBytesPerSecond(16 * grads.size());
  const double visibility_flops = evaluated * nerf::DenseForwardFlops(density);
  const double field_flops = 3 * kept * nerf::DenseForwardFlops(both);
  std::vector<nerf::RooflineRow> rows;
  rows.push_back({"draw rays", t.sample, "-", 0, 0, "", ""});
  rows.push_back({"march", t.march, nerf::StrCat(std::round(marched / 1e6), " M samples"), marched / t.march / 1e6, 0,
                  "M samples/s", ""});
  rows.push_back({"hash encoding", t.encode, Giga(evaluated * levels * 8, "lookups"),
                  evaluated * levels * 8 / t.encode / 1e9,
                  gather / 1e9, "G lookups/s", "random gather, cache-resident 1 MiB table"});
  rows.push_back({"density MLP, evaluated samples", t.visibility, Giga(visibility_flops, "FLOP"),
                  visibility_flops / t.visibility / 1e9,
                  limit_density.gflops, "GFLOP/s", limit_density.name});
  rows.push_back({"loss + MLPs fwd/bwd, kept samples", t.field, Giga(field_flops, "FLOP"), field_flops / t.field / 1e9,
                  limit_both.gflops, "GFLOP/s", limit_both.name});
  rows.push_back({"hash scatter", t.hash_backward, Giga(kept * levels * 8, "updates"),
                  kept * levels * 8 / t.hash_backward / 1e9, scatter / 1e9, "G updates/s",
                  "random read-modify-write, cache-resident 1 MiB table"});
  rows.push_back({"Adam", t.adam, Giga(adam_bytes, "B"), adam_bytes / t.adam / 1e9, stream / 1e9, "GB/s",
                  "streaming copy"});
  rows.push_back({"occupancy updates", t.occupancy, "-", 0, 0, "", ""});
  if (t.cameras > 0) rows.push_back({"cameras", t.cameras, "-", 0, 0, "", ""});
  std::printf("fp32 GEMM peak (Eigen, 1024^3): %.0f GFLOP/s; MLP products in %s (bf16 runs on %s here)\n", gemm_peak,
              nerf::MlpPrecision(model.layout().config()) == nerf::DensePrecision::kBf16 ? "bf16" : "fp32",
              nerf::DenseBf16BackendName(nerf::ActiveDenseBf16Backend()));
  std::printf("random gather / read-modify-write over the whole %zu MiB table (the floor): %.3f / %.3f G per s\n",
              table_bytes >> 20, nerf::GatherProbeRate(table_bytes) / 1e9, nerf::ScatterProbeRate(table_bytes) / 1e9);
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  nerf::ReexecWithHugePageMalloc(argv);  // as the nerf command does
  if (argc < 3) {
    std::cerr << "usage: fast_profile SCENE_DIR STEPS [half_res|downsample] [n_test_views]\n";
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  nerf::SceneLoadOptions load;
  const int reduce = argc > 3 ? std::stoi(argv[3]) : 1;
  load.blender.half_res = reduce > 1;
  load.llff.downsample = reduce;
  const nerf::Scene scene = nerf::LoadScene(argv[1], load);
  const nerf::PreparedScene prepared = nerf::PrepareScene(scene, {});
  const double load_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  // The configuration `nerf train` gives this scene: the defaults and the scene's presets (by its
  // ray space and kind), before the environment's overrides.
  nerf::PipelineConfig pipeline_config;
  for (const nerf::AppliedPreset& preset : nerf::ScenePresets(prepared, "fast")) {
    nerf::ApplyPreset(preset, &pipeline_config);
    std::printf("preset %s: %s\n", preset.name.c_str(), preset.values.dump().c_str());
  }
  nerf::FastModelConfig config = pipeline_config.fast;
  if (const char* c = std::getenv("COLOUR_LAYERS")) config.field.colour_hidden_layers = std::stoi(c);
  if (const char* t = std::getenv("LOG2T")) config.field.grid.log2_table_size = std::stoi(t);
  if (const char* b = std::getenv("BATCH")) config.batch_samples = std::stoi(b);
  if (const char* d = std::getenv("DISTORTION")) config.distortion_weight = std::stod(d);
  if (const char* b = std::getenv("BF16")) config.field.mlp_precision = std::stoi(b) != 0 ? "bf16" : "fp32";
  if (const char* r = std::getenv("REFINE")) config.refine_cameras = r;  // auto | on | off
  if (const char* n = std::getenv("NDC_STEPS")) config.ndc_depth_steps = std::stoi(n);
  if (const char* e = std::getenv("ERROR_SAMPLING")) config.error_sampling = std::stod(e);
  if (const char* l2 = std::getenv("HASH_L2")) config.hash_l2 = std::stod(l2);
  nerf::FastModel model(config, &prepared);
  const int steps = std::stoi(argv[2]);
  const auto train_start = Clock::now();
  for (int s = 1; s <= steps; ++s) {
    const nerf::StepStats stats = model.Step();
    if (s % 100 == 0 || s == steps) {
      std::printf("step %d  train psnr %.2f  %.1f s  %s\n", s, stats.psnr,
                  std::chrono::duration<double>(Clock::now() - train_start).count(), model.Describe().c_str());
    }
  }
  const double train_seconds = std::chrono::duration<double>(Clock::now() - train_start).count();
  const nerf::FastStepTimings& t = model.timings();
  std::printf("load %.1f s, train %.1f s: sample %.2f march %.2f encode %.2f visibility %.2f field %.2f hash-bwd %.2f "
              "cameras %.2f adam %.2f occupancy %.2f\n",
              load_seconds, train_seconds, t.sample, t.march, t.encode, t.visibility, t.field, t.hash_backward, t.cameras,
              t.adam, t.occupancy);
  std::printf("%.2f M samples/s (training, all stages); %.1f %% of the marched samples evaluated, %.1f %% kept\n",
              t.samples / train_seconds / 1e6, 100 * t.evaluated / t.samples,
              100 * (t.samples - t.occluded) / t.samples);
  std::printf("\nRoofline of the training steps (probes run now, on %d threads):\n%s\n", omp_get_max_threads(),
              nerf::RooflineTable(TrainingRoofline(model, steps)).c_str());
  const int n_test = argc > 4 ? std::stoi(argv[4]) : 3;
  const std::vector<int> test = prepared.ViewsInSplit(nerf::Split::kTest);
  double mse = 0, render_seconds = 0;
  for (int k = 0; k < n_test && k < static_cast<int>(test.size()); ++k) {
    const nerf::PreparedView& view = prepared.views[test[k]];
    const auto render_start = Clock::now();
    const nerf::RenderedImage image = model.Render(view.camera, view.world_from_cam);
    render_seconds += std::chrono::duration<double>(Clock::now() - render_start).count();
    mse += nerf::MeanSquaredError(image.rgb, view.rgb);
  }
  std::printf("test psnr %.2f over %d views, %.2f s per frame\n", nerf::Psnr(mse / n_test), n_test,
              render_seconds / n_test);
  return 0;
}
