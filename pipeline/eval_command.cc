#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "pipeline/commands.h"
#include "pipeline/heldout_eval.h"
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
  CheckSceneMatchesCheckpoint(checkpoint, args.checkpoint, loaded, args.allow_other_scene);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeModel(info.config, &scene);
  model->LoadState(checkpoint);
  const std::vector<int> views = scene.ViewsInSplit(split);
  CheckInput(!views.empty(), data_dir, "has no ", args.split, " views");

  std::vector<Image> rendered;
  const HeldOutMetrics metrics = EvaluateFull(*model, scene, views, &rendered);
  json per_view = json::array();
  for (size_t k = 0; k < views.size(); ++k) {
    const PreparedView& view = scene.views[views[k]];
    per_view.push_back({{"name", view.name}, {"psnr", metrics.view_psnr[k]}, {"ssim", metrics.view_ssim[k]}});
    if (!args.json) {
      std::printf("%-24s PSNR %6.2f dB  SSIM %.4f\n", view.name.c_str(), metrics.view_psnr[k], metrics.view_ssim[k]);
    }
    if (!args.out_dir.empty()) {
      WriteImage((fs::path(args.out_dir) / (fs::path(view.name).stem().string() + ".png")).string(), rendered[k]);
    }
  }
  const double seconds_per_view = metrics.render_seconds / views.size();
  if (args.json) {
    json out = {{"psnr", metrics.psnr},
                {"ssim", metrics.ssim},
                {"psnr_of_mean_mse", metrics.psnr_of_mean_mse},
                {"split", args.split},
                {"step", checkpoint.step},
                {"seconds_per_view", seconds_per_view},
                {"views", per_view}};
    std::cout << out.dump() << std::endl;
  } else {
    std::printf("mean over %zu %s views: PSNR %.2f dB  SSIM %.4f  (%.2f s per view)\n", views.size(),
                args.split.c_str(), metrics.psnr, metrics.ssim, seconds_per_view);
  }
  return 0;
}

}  // namespace nerf
