// Profiles the fast model's training step on a Blender or LLFF scene: per-stage wall time, samples
// per second, and held-out PSNR. Usage:
//   fast_profile SCENE_DIR STEPS [half_res|downsample] [n_test_views]
// Environment overrides for experiments: LOG2T (table size), BATCH (samples per step), DISTORTION
// (distortion-loss weight), BF16=0/1 (MLP products, nerf/networks/dense_kernels.h).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "datasets/scene_loader.h"
#include "nerf/models/fast/fast_model.h"
#include "util/huge_page_malloc.h"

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
  nerf::FastModelConfig config;
  if (const char* t = std::getenv("LOG2T")) config.field.grid.log2_table_size = std::stoi(t);
  if (const char* b = std::getenv("BATCH")) config.batch_samples = std::stoi(b);
  if (const char* d = std::getenv("DISTORTION")) {
    config.distortion_weight = config.distortion_weight_ndc = std::stod(d);
  }
  if (const char* b = std::getenv("BF16")) config.field.bf16_mlp = std::stoi(b) != 0;
  if (const char* r = std::getenv("REFINE")) config.refine_cameras = r;  // auto | on | off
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
  std::printf("load %.1f s, train %.1f s: sample %.2f march %.2f field %.2f hash-bwd %.2f cameras %.2f adam %.2f "
              "occupancy %.2f\n",
              load_seconds, train_seconds, t.sample, t.march, t.field, t.hash_backward, t.cameras, t.adam, t.occupancy);
  std::printf("%.2f M samples/s (training, all stages)\n", t.samples / train_seconds / 1e6);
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
