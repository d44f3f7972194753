#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "datasets/llff_loader.h"
#include "pipeline/commands.h"
#include "pipeline/session.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

// The images_N folder whose width is nearest 504 px, the resolution NeRF is evaluated at on LLFF.
int ChooseDownsample(const std::string& scene_dir) {
  int best = 1;
  double best_gap = std::numeric_limits<double>::infinity();
  for (int factor : {1, 2, 4, 8}) {
    const fs::path folder = fs::path(scene_dir) / (factor == 1 ? "images" : "images_" + std::to_string(factor));
    if (!fs::is_directory(folder)) continue;
    const std::vector<std::string> files = ListImageFiles(folder.string());
    if (files.empty()) continue;
    const double gap = std::abs(ReadImageSize(files.front()).width - 504.0);
    if (gap < best_gap) {
      best_gap = gap;
      best = factor;
    }
  }
  return best;
}

}  // namespace

int RunEndToEnd(const RunArgs& args, Clock::time_point process_start) {
  EnsureWritableFolder(args.out_dir);
  const std::string scene_dir = (fs::path(args.out_dir) / "scene").string();
  const std::string train_dir = (fs::path(args.out_dir) / "train").string();

  std::printf("== 1/3 poses (COLMAP) ==\n");
  PosesArgs poses = args.poses;
  poses.images_dir = args.images_dir;
  poses.scene_dir = scene_dir;
  RunPoses(poses);

  std::printf("== 2/3 training ==\n");
  TrainArgs train;
  train.data_dir = scene_dir;
  train.out_dir = train_dir;
  train.overrides = args.overrides;
  // 7 minutes of training leave room for poses (~1.5 min) and the video (~4 min) in 15 minutes.
  if (train.overrides.minutes < 0 && train.overrides.steps < 0) train.overrides.minutes = 7;
  if (train.overrides.downsample < 0) train.overrides.downsample = ChooseDownsample(scene_dir);
  // The training budget counts from the start of training, not of the whole run.
  const int trained = RunTrain(train, Clock::now());
  if (trained != 0) return trained;

  std::printf("== 3/3 video ==\n");
  RenderArgs render;
  render.checkpoint = (fs::path(train_dir) / "final.ckpt").string();
  render.out_dir = args.out_dir;
  render.frames = args.frames;
  render.scale = args.video_scale;
  const int rendered = RunRender(render);
  if (rendered != 0) return rendered;
  const double minutes = std::chrono::duration<double>(Clock::now() - process_start).count() / 60.0;
  std::printf("Done in %.1f min. Video: %s\n", minutes, (fs::path(args.out_dir) / "video_rgb.mp4").string().c_str());
  return 0;
}

}  // namespace nerf
