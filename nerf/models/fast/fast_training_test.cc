// Fast-field training on the embedded 100x100 lego: held-out PSNR must rise by a clear margin within
// a short budget, and the occupancy grid must have found empty space.
#include <gtest/gtest.h>

#include <chrono>

#include "datasets/blender_loader.h"
#include "nerf/models/fast/fast_model.h"
#include "util/test_util.h"

namespace nerf {
namespace {

double HeldOutPsnr(const TrainableModel& model, const PreparedScene& scene, const std::vector<int>& views) {
  double mse = 0;
  for (int v : views) {
    const PreparedView& view = scene.views[v];
    mse += MeanSquaredError(model.Render(view.camera, view.world_from_cam).rgb, view.rgb);
  }
  return Psnr(mse / views.size());
}

TEST(FastTraining, HeldOutPsnrRisesOnEmbeddedLego) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  const std::vector<int> test_views = {scene.ViewsInSplit(Split::kTest)[0], scene.ViewsInSplit(Split::kTest)[5]};
  FastModelConfig config;
  config.field.grid.log2_table_size = 16;
  config.field.grid.finest_resolution = 256;
  config.batch_samples = 1 << 16;
  config.seed = 3;
  FastModel model(config, &scene);
  const double initial = HeldOutPsnr(model, scene, test_views);
  const auto start = std::chrono::steady_clock::now();
  for (int step = 0; step < 300; ++step) model.Step();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double final_psnr = HeldOutPsnr(model, scene, test_views);
  std::cout << "held-out PSNR " << initial << " -> " << final_psnr << " dB in 300 steps, " << seconds
            << " s; " << model.Describe() << "\n";
  EXPECT_GT(final_psnr, initial + 8.0);
  EXPECT_GT(final_psnr, 20.0);
  EXPECT_LT(model.occupancy().OccupiedFraction(), 0.5);
}

}  // namespace
}  // namespace nerf
