// NeRF-only training on the embedded 100x100 lego: held-out PSNR must rise by a clear margin within
// the test's budget (a few hundred steps of a small network on 2 cores).
#include <gtest/gtest.h>

#include <chrono>

#include "datasets/blender_loader.h"
#include "nerf/models/seed/render_image.h"
#include "nerf/models/seed/trainer.h"
#include "util/test_util.h"

namespace nerf {
namespace {

double HeldOutPsnr(const NerfTrainer& trainer, const PreparedScene& scene, const std::vector<int>& views) {
  double mse = 0;
  for (int v : views) {
    const PreparedView& view = scene.views[v];
    const RenderedImage image = RenderImage(trainer.renderer(), trainer.params().data(), view.camera,
                                            view.world_from_cam, scene.space);
    mse += MeanSquaredError(image.rgb, view.rgb);
  }
  return Psnr(mse / views.size());
}

TEST(NerfTraining, HeldOutPsnrRisesOnEmbeddedLego) {
  BlenderOptions blender;
  blender.half_res = true;  // 50x50
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", blender), {});
  const std::vector<int> test_views = {scene.ViewsInSplit(Split::kTest)[0], scene.ViewsInSplit(Split::kTest)[5]};

  NerfModelConfig model;
  model.depth = model.depth_fine = 4;
  model.width = model.width_fine = 64;
  model.skips = {2};
  model.n_samples = 32;
  model.n_importance = 32;
  model.white_background = scene.white_background;
  TrainOptions options;
  options.batch_rays = 512;
  options.learning_rate = 2e-3;
  options.seed = 1;
  NerfTrainer trainer(model, options, &scene);
  const double initial = HeldOutPsnr(trainer, scene, test_views);
  const auto start = std::chrono::steady_clock::now();
  double train_psnr = 0;
  for (int step = 0; step < 300; ++step) train_psnr = trainer.Step().psnr;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double final_psnr = HeldOutPsnr(trainer, scene, test_views);
  std::cout << "held-out PSNR " << initial << " -> " << final_psnr << " dB (train " << train_psnr
            << ") in 300 steps, " << seconds << " s\n";
  // Measured: 9.2 -> 25.6 dB in 300 steps (22 s on 2 cores). The margins leave room for other
  // seeds and compilers, not for a broken gradient (which stays near the initial 9 dB).
  EXPECT_GT(final_psnr, initial + 8.0);
  EXPECT_GT(final_psnr, 20.0);
}

}  // namespace
}  // namespace nerf
