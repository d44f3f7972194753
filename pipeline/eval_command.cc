#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "pipeline/commands.h"
#include "pipeline/image_metrics.h"
#include "pipeline/report.h"
#include "pipeline/session.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

int RunEval(const EvalArgs& args) {
  const Checkpoint checkpoint = LoadCheckpoint(args.checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, args.checkpoint);
  Split split;
  if (args.split == "test") split = Split::kTest;
  else if (args.split == "train") split = Split::kTrain;
  else if (args.split == "val") split = Split::kVal;
  else throw InputError(StrCat("--split: expected test, train or val, got '", args.split, "'"));
  const std::string data_dir = args.data_dir.empty() ? info.data_dir : args.data_dir;
  if (!args.out_dir.empty()) EnsureWritableFolder(args.out_dir);

  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/true);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeModel(info.config, &scene);
  model->LoadState(checkpoint);
  const std::vector<int> views = scene.ViewsInSplit(split);
  CheckInput(!views.empty(), data_dir, "has no ", args.split, " views");

  json per_view = json::array();
  double psnr_sum = 0, ssim_sum = 0, mse_sum = 0, seconds = 0;
  for (int v : views) {
    const PreparedView& view = scene.views[v];
    const auto start = std::chrono::steady_clock::now();
    const RenderedImage rendered = model->Render(view.camera, view.world_from_cam);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double mse = MeanSquaredError(rendered.rgb, view.rgb);
    const double psnr = Psnr(mse), ssim = Ssim(rendered.rgb, view.rgb);
    psnr_sum += psnr;
    ssim_sum += ssim;
    mse_sum += mse;
    per_view.push_back({{"name", view.name}, {"psnr", psnr}, {"ssim", ssim}});
    if (!args.json) std::printf("%-24s PSNR %6.2f dB  SSIM %.4f\n", view.name.c_str(), psnr, ssim);
    if (!args.out_dir.empty()) {
      WriteImage((fs::path(args.out_dir) / (fs::path(view.name).stem().string() + ".png")).string(), rendered.rgb);
    }
  }
  const double n = views.size();
  if (args.json) {
    json out = {{"psnr", psnr_sum / n},
                {"ssim", ssim_sum / n},
                {"psnr_of_mean_mse", Psnr(mse_sum / n)},
                {"split", args.split},
                {"step", checkpoint.step},
                {"seconds_per_view", seconds / n},
                {"views", per_view}};
    std::cout << out.dump() << std::endl;
  } else {
    std::printf("mean over %zu %s views: PSNR %.2f dB  SSIM %.4f  (%.2f s per view)\n", views.size(),
                args.split.c_str(), psnr_sum / n, ssim_sum / n, seconds / n);
  }
  return 0;
}

}  // namespace nerf
