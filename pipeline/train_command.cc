#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "nerf/model.h"
#include "pipeline/commands.h"
#include "pipeline/config.h"
#include "pipeline/progress.h"
#include "pipeline/report.h"
#include "pipeline/session.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Defaults, then the scene kind's seed-model defaults, then the config file, then the flags.
PipelineConfig BuildConfig(const ConfigOverrides& o, SceneKind kind) {
  PipelineConfig config;
  ApplySeedModelDefaults(kind, &config);
  if (!o.config_file.empty()) {
    json object;
    try {
      object = json::parse(ReadFileToString(o.config_file));
    } catch (const json::exception& e) {
      throw InputError(StrCat(o.config_file, ": invalid JSON (", e.what(), ")"));
    }
    ApplyConfigJson(object, o.config_file, &config);
  }
  if (!o.model.empty()) config.model = o.model;
  if (o.minutes >= 0) {
    config.minutes = o.minutes;
    if (o.steps < 0) config.steps = 0;
  }
  if (o.steps >= 0) {
    config.steps = o.steps;
    if (o.minutes < 0) config.minutes = 0;
  }
  if (!o.ndc.empty()) config.ndc = o.ndc;
  if (!o.white_background.empty()) config.white_background = o.white_background;
  if (o.downsample >= 0) config.llff_downsample = o.downsample;
  if (o.half_res) config.blender_half_res = true;
  if (o.seed >= 0) config.seed = static_cast<uint64_t>(o.seed);
  config.fast.seed = config.nerf_train.seed = config.seed;
  if (config.minutes <= 0 && config.steps <= 0) config.minutes = 10;  // stated in --help
  config.Check();
  return config;
}

// Held-out PSNR during training on every k-th pixel of each row and column (k keeps ~200 px per side):
// the camera scaled by 1/k shoots exactly the rays of pixels (k i, k j), so this is an unbiased
// estimate of the full-image PSNR at 1/k^2 of the cost. `nerf eval` reports the full images.
double HeldOutPsnr(const TrainableModel& model, const PreparedScene& scene, const std::vector<int>& views) {
  double se = 0;
  size_t count = 0;
  for (int v : views) {
    const PreparedView& view = scene.views[v];
    const int k = std::max(1, view.camera.width / 200);
    PinholeCamera camera = view.camera;
    camera.width = (view.camera.width + k - 1) / k;
    camera.height = (view.camera.height + k - 1) / k;
    camera.fx /= k;
    camera.fy /= k;
    camera.cx /= k;
    camera.cy /= k;
    const Image rendered = model.Render(camera, view.world_from_cam).rgb;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        for (int c = 0; c < 3; ++c) {
          const double d = rendered.at(x, y, c) - view.rgb.at(x * k, y * k, c);
          se += d * d;
          ++count;
        }
      }
    }
  }
  return Psnr(se / count);
}

}  // namespace

int RunTrain(const TrainArgs& args, Clock::time_point process_start) {
  if (args.resume && !args.overrides.config_file.empty()) {
    throw InputError("--resume continues with the checkpoint's configuration; do not give --config too");
  }
  EnsureWritableFolder(args.out_dir);
  const std::string last_path = (fs::path(args.out_dir) / "last.ckpt").string();
  const std::string final_path = (fs::path(args.out_dir) / "final.ckpt").string();

  PipelineConfig config;
  Checkpoint resumed;
  if (args.resume) {
    CheckInput(fs::exists(last_path), last_path, "no checkpoint to resume from");
    resumed = LoadCheckpoint(last_path);
    config = ParseCheckpointMetadata(resumed, last_path).config;
    if (args.overrides.minutes >= 0) config.minutes = args.overrides.minutes, config.steps = 0;
    if (args.overrides.steps >= 0) config.steps = args.overrides.steps, config.minutes = 0;
    config.Check();
  } else {
    // The data format picks the seed model's defaults (nerf-pytorch's fern or lego config).
    const SceneFormat format = DetectSceneFormat(args.data_dir);
    config = BuildConfig(args.overrides, format == SceneFormat::kBlender ? SceneKind::kSynthetic
                                                                         : SceneKind::kForwardFacing);
  }

  std::fprintf(stderr, "[train] loading %s\n", args.data_dir.c_str());
  LoadedScene loaded = LoadSceneForTraining(args.data_dir, config, /*load_images=*/true);
  ReportSetup(loaded, config, args.out_dir);
  WriteStringAtomically((fs::path(args.out_dir) / "config.json").string(), ConfigToJson(config).dump(2) + "\n");
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeModel(config, &scene);
  if (args.resume) model->LoadState(resumed);
  std::printf("Model: %s\n", model->Describe().c_str());
  std::fflush(stdout);

  std::vector<int> eval_views = scene.ViewsInSplit(Split::kTest);
  if (eval_views.empty()) eval_views = scene.ViewsInSplit(Split::kTrain);
  eval_views.resize(std::min<size_t>(eval_views.size(), config.eval_views));

  TrainingReport report((fs::path(args.out_dir) / "report").string());
  if (args.resume) report.LoadExisting();
  const double time_offset = report.rows().empty() ? 0.0 : report.rows().back().wall_seconds;
  const std::string metadata = CheckpointMetadata(config, loaded);
  auto save = [&](const std::string& path) {
    Checkpoint checkpoint;
    checkpoint.config_json = metadata;
    model->SaveState(&checkpoint);
    SaveCheckpoint(path, checkpoint);
  };

  const double budget_seconds = config.minutes * 60.0;
  const int64_t target_steps = config.steps;
  Progress progress("train", target_steps > 0 ? static_cast<double>(target_steps - model->step()) : 0, "steps",
                    budget_seconds > 0 ? budget_seconds - Seconds(process_start) : 0);
  const int64_t first_step = model->step();
  double last_eval = Seconds(process_start), last_checkpoint = last_eval, last_row = last_eval;
  double recent_psnr_sum = 0;
  int recent_count = 0;
  bool stopped = false;
  double last_step_seconds = 0;
  InstallStopHandler();
  while (true) {
    if (target_steps > 0 && model->step() >= target_steps) break;
    // Inside a minutes budget, stop when one more step (at the recent rate) and the checkpoint
    // would not fit: the final checkpoint is what the budget measures.
    if (budget_seconds > 0 && Seconds(process_start) + last_step_seconds + 1.0 >= budget_seconds) break;
    if (StopRequested()) {
      stopped = true;
      break;
    }
    const double step_start = Seconds(process_start);
    model->SetRunProgress(budget_seconds > 0  ? step_start / budget_seconds
                          : target_steps > 0 ? static_cast<double>(model->step()) / target_steps
                                             : 0.0);
    const StepStats stats = model->Step();
    last_step_seconds = Seconds(process_start) - step_start;
    if (std::isfinite(stats.psnr)) {
      recent_psnr_sum += stats.psnr;
      ++recent_count;
    }
    const double now = Seconds(process_start);
    char extra[96];
    std::snprintf(extra, sizeof(extra), "step %lld  train PSNR %.2f", static_cast<long long>(model->step()), stats.psnr);
    progress.Update(static_cast<double>(model->step() - first_step), extra);
    const bool eval_due = now - last_eval >= config.eval_every_seconds && !eval_views.empty();
    if (eval_due || now - last_row >= 10.0) {
      MetricsRow row;
      row.step = model->step();
      row.train_psnr = recent_count ? recent_psnr_sum / recent_count : stats.psnr;
      recent_psnr_sum = 0;
      recent_count = 0;
      if (eval_due) {
        row.heldout_psnr = HeldOutPsnr(*model, scene, eval_views);
        last_eval = Seconds(process_start);
      }
      row.wall_seconds = time_offset + Seconds(process_start);
      report.Add(row);
      report.Write();
      last_row = now;
    }
    if (now - last_checkpoint >= config.checkpoint_every_seconds) {
      save(last_path);
      last_checkpoint = now;
    }
  }
  save(last_path);
  if (stopped) {
    progress.Finish("stopped");
    std::printf("Stopped at step %lld; checkpoint saved to %s (continue with --resume)\n",
                static_cast<long long>(model->step()), last_path.c_str());
    report.Write();
    return 130;
  }
  save(final_path);
  const double checkpoint_seconds = time_offset + Seconds(process_start);
  progress.Finish(StrCat("step ", model->step()));

  // Final held-out evaluation and side-by-side views.
  MetricsRow row;
  row.step = model->step();
  row.wall_seconds = checkpoint_seconds;
  row.train_psnr = recent_count ? recent_psnr_sum / recent_count : (report.rows().empty() ? 0 : report.rows().back().train_psnr);
  if (!eval_views.empty()) {
    double mse = 0;
    for (int v : eval_views) {
      const PreparedView& view = scene.views[v];
      const RenderedImage rendered = model->Render(view.camera, view.world_from_cam);
      mse += MeanSquaredError(rendered.rgb, view.rgb);
      WriteImage((fs::path(args.out_dir) / "report" / ("heldout_" + fs::path(view.name).stem().string() + ".png")).string(),
                 SideBySide(rendered.rgb, view.rgb));
    }
    row.heldout_psnr = Psnr(mse / eval_views.size());
  }
  report.Add(row);
  report.Write();
  std::printf("Trained %lld steps in %.1f s; held-out PSNR %.2f dB on %zu view(s)\n",
              static_cast<long long>(model->step()), checkpoint_seconds, row.heldout_psnr, eval_views.size());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("Peak memory: %.2f GiB\n", usage.ru_maxrss / 1048576.0);
  std::printf("Final checkpoint: %s\nReport: %s\n", final_path.c_str(),
              (fs::path(args.out_dir) / "report" / "psnr_vs_time.png").string().c_str());
  return 0;
}

}  // namespace nerf
