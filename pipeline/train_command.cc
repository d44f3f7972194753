#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "nerf/models/model.h"
#include "pipeline/camera_export.h"
#include "pipeline/commands.h"
#include "pipeline/config.h"
#include "pipeline/flat_curve_rule.h"
#include "pipeline/heldout_curve.h"
#include "pipeline/heldout_eval.h"
#include "pipeline/presets.h"
#include "pipeline/progress.h"
#include "pipeline/report.h"
#include "pipeline/report_page.h"
#include "pipeline/run_summary.h"
#include "pipeline/session.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/folder_lock.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// The config file, then the command line's options in the order given; a budget given on the
// command line replaces the other kind of budget.
void ApplyOverrides(const ConfigOverrides& o, PipelineConfig* config) {
  if (!o.config_file.empty()) {
    const std::vector<AppliedPreset> presets = config->presets;  // a file's record is not this run's
    ApplyConfigText(ReadFileToString(o.config_file), o.config_file, config);
    config->presets = presets;
  }
  for (const OptionOverride& value : o.values) {
    ApplyOptionText(value.key, value.value, value.flag == "--set" ? StrCat("--set ", value.key, "=", value.value)
                                                                  : StrCat(value.flag, " ", value.value),
                    config);
  }
  if (o.Has("minutes") && !o.Has("steps")) config->steps = 0;
  if (o.Has("steps") && !o.Has("minutes")) config->minutes = 0;
  config->fast.seed = config->nerf_train.seed = config->seed;
}

// Defaults, then the presets for what the scene setup decided and the model, then the budget
// preset if neither the config file nor the flags give a budget, then the command's presets, then
// the config file and the flags.
PipelineConfig BuildConfig(const TrainArgs& args, const PreparedScene& scene) {
  PipelineConfig given;  // the model and the budget come from the file or the flags
  ApplyOverrides(args.overrides, &given);
  PipelineConfig config;
  for (const AppliedPreset& preset : ScenePresets(scene, given.model)) ApplyPreset(preset, &config);
  if (given.minutes <= 0 && given.steps <= 0) ApplyPreset(BudgetPreset(args.command, scene, given.model), &config);
  for (const AppliedPreset& preset : CommandPresets(args.command)) ApplyPreset(preset, &config);
  ApplyOverrides(args.overrides, &config);
  config.Check();
  return config;
}

std::string SceneLine(const LoadedScene& loaded) {
  const PreparedScene& p = loaded.prepared;
  return StrCat(SceneKindName(p.kind), " scene, ", loaded.format == SceneFormat::kLlff ? "LLFF" : "Blender", ", ",
                p.views.front().camera.width, "x", p.views.front().camera.height, ", ",
                p.ViewsInSplit(Split::kTrain).size(), " training and ", p.ViewsInSplit(Split::kTest).size(),
                " held-out views");
}

// The region samples live in, in the scene's normalised world, for the camera plot: the unit cube
// of a contracted space, the fast model's box otherwise; none for NDC (its box is in NDC space).
std::pair<Eigen::Vector3f, Eigen::Vector3f> SamplingRegionBounds(const PreparedScene& scene, const PipelineConfig& config) {
  if (scene.space.ndc) return {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
  if (scene.space.contracted) return {Eigen::Vector3f::Constant(-1), Eigen::Vector3f::Constant(1)};
  const SamplingBox box = MakeSamplingBox(scene, config.fast);
  return {box.min, box.max};
}

}  // namespace

// --resume continues the checkpoint's run: only its budget may change.
void RefuseOverridesOnResume(const ConfigOverrides& o) {
  std::vector<std::string> given;
  if (!o.config_file.empty()) given.push_back("--config");
  for (const OptionOverride& value : o.values) {
    if (value.key == "minutes" || value.key == "steps") continue;
    const std::string flag = value.flag == "--set" ? StrCat("--set ", value.key) : value.flag;
    if (std::find(given.begin(), given.end(), flag) == given.end()) given.push_back(flag);
  }
  if (given.empty()) return;
  std::string list;
  for (const std::string& flag : given) list += (list.empty() ? "" : ", ") + flag;
  throw InputError(StrCat("--resume continues the checkpoint's run with its configuration; only --minutes or --steps "
                          "may change, but ", list, " was given. Start a new run in another folder instead."));
}

namespace {

// The configuration the run's scene is loaded with: a new run's from the defaults, the config file
// and the flags (the presets, which depend on the scene, follow in SceneConfig; they set no option
// of loading or scene setup); a resumed run's from its checkpoint (loaded into *resumed, its
// metadata into *info), with only the budget changed.
PipelineConfig LoadingConfig(const TrainArgs& args, const std::string& last_path, const std::string& final_path,
                             Checkpoint* resumed, CheckpointInfo* info) {
  if (!args.resume) {
    PipelineConfig config;
    ApplyOverrides(args.overrides, &config);
    return config;
  }
  CheckInput(fs::exists(last_path), last_path, "no checkpoint to resume from");
  *resumed = LoadCheckpoint(last_path);
  *info = ParseCheckpointMetadata(*resumed, last_path);
  PipelineConfig config = info->config;
  ApplyOverrides(args.overrides, &config);  // only the budget (RefuseOverridesOnResume)
  config.Check();
  std::printf("Resuming from %s: step %lld of the run on %s; budget %s\n", last_path.c_str(),
              static_cast<long long>(resumed->step()), info->data_dir.c_str(),
              config.steps > 0 ? StrCat(config.steps, " steps in all").c_str()
                               : StrCat(config.minutes, " more minutes").c_str());
  // The previous run's final checkpoint is kept, under a name that says it is not this run's.
  if (fs::exists(final_path)) {
    const fs::path kept = fs::path(args.out_dir) / StrCat("final_step", LoadCheckpoint(final_path).step(), ".ckpt");
    fs::rename(final_path, kept);
    std::printf("The previous final checkpoint is kept as %s\n", kept.string().c_str());
  }
  return config;
}

// One `nerf train`: load, train to the budget with checkpoints and the held-out curve, then the
// final evaluation and the report.
class TrainingRun {
 public:
  TrainingRun(const TrainArgs& args, Clock::time_point process_start)
      : args_(args),
        process_start_(process_start),
        last_path_((fs::path(args.out_dir) / "last.ckpt").string()),
        final_path_((fs::path(args.out_dir) / "final.ckpt").string()),
        config_path_((fs::path(args.out_dir) / "config.json").string()),
        report_dir_(fs::path(args.out_dir) / "report"),
        config_(LoadingConfig(args, last_path_, final_path_, &resumed_, &resumed_info_)),
        loaded_(Load()),
        model_(MakeModel(config_, &loaded_.prepared)),
        load_seconds_(Seconds(process_start)),
        report_(report_dir_.string()),
        curve_(loaded_.prepared, config_, report_dir_),
        metadata_(CheckpointMetadata(config_, loaded_)) {
    if (args.resume) model_->LoadState(resumed_);
    std::printf("Model: %s\n", model_->Describe().c_str());
    std::fflush(stdout);
    std::printf("Held-out curve: %s\n", curve_.Description().c_str());
    if (args.resume) report_.LoadExisting();
    time_offset_ = report_.rows().empty() ? 0.0 : report_.rows().back().wall_seconds;
    saved_step_ = args.resume ? model_->step() : -1;
  }

  // Trains to the budget and writes final.ckpt; false when stopped by a signal (last.ckpt kept).
  bool Train() {
    const double budget_seconds = config_.minutes * 60.0;
    const int64_t target_steps = config_.steps;
    Progress progress("train", target_steps > 0 ? static_cast<double>(target_steps - model_->step()) : 0, "steps",
                      budget_seconds > 0 ? budget_seconds - Now() : 0);
    const int64_t first_step = model_->step();
    double last_checkpoint = Now(), last_row = last_checkpoint, last_step_seconds = 0;
    FlatCurveRule flat_curve(config_.stop_when_flat_minutes, config_.stop_when_flat_db);
    training_end_ = target_steps > 0 ? StrCat("the budget of ", target_steps, " steps")
                                     : StrCat("the budget of ", config_.minutes, " minutes");
    while (true) {
      if (target_steps > 0 && model_->step() >= target_steps) break;
      // Inside a minutes budget, stop when one more step (at the recent rate) and the checkpoint
      // would not fit: the final checkpoint is what the budget measures.
      if (budget_seconds > 0 && Now() + last_step_seconds + 1.0 >= budget_seconds) break;
      if (StopRequested()) return Stopped(&progress);
      const double step_start = Now();
      model_->SetRunProgress(budget_seconds > 0  ? step_start / budget_seconds
                             : target_steps > 0 ? static_cast<double>(model_->step()) / target_steps
                                                : 0.0);
      const StepStats stats = model_->Step();
      if (!stats.non_finite.empty()) RefuseNonFiniteStep(stats, &progress);
      last_step_seconds = Now() - step_start;
      if (std::isfinite(stats.psnr)) {
        recent_psnr_sum_ += stats.psnr;
        ++recent_count_;
      }
      const double now = Now();
      char extra[128];
      int used = std::snprintf(extra, sizeof(extra), "step %lld  train PSNR %.2f",
                               static_cast<long long>(model_->step()), stats.psnr);
      if (std::isfinite(stats.camera_correction_deg)) {
        std::snprintf(extra + used, sizeof(extra) - used, "  cameras moved %.3f deg", stats.camera_correction_deg);
      }
      progress.Update(static_cast<double>(model_->step() - first_step), extra);
      if (!stats.event.empty()) progress.Note(StrCat("step ", model_->step(), ": ", stats.event));
      if (stats.field_restarted) flat_curve.Restart();
      const bool eval_due = curve_.Due(now);
      if (eval_due || now - last_row >= 10.0) {
        const double estimate = AddRow(stats.psnr, now, eval_due);
        last_row = now;
        if (eval_due && flat_curve.Add(time_offset_ + now, estimate)) {
          training_end_ = StrCat("at ", FormatDuration(time_offset_ + now), ", before the budget: ", flat_curve.Reason());
          progress.Note(StrCat("step ", model_->step(), ": training ends ", training_end_));
          break;
        }
      }
      if (now - last_checkpoint >= config_.checkpoint_every_seconds) {
        Save(last_path_);
        last_checkpoint = now;
      }
    }
    Save(last_path_);
    checkpoint_seconds_ = time_offset_ + Now();  // the trained model, in last.ckpt
    progress.Finish(StrCat("step ", model_->step()));
    // Baked once here and saved in final.ckpt, so that its evaluations and videos do not bake again.
    const double bake_start = Now();
    if (model_->PrepareForRendering()) {
      bake_seconds_ = Now() - bake_start;
      std::printf("Prepared the model for rendering in %.1f s (saved in final.ckpt)\n", bake_seconds_);
    }
    Save(final_path_);
    return true;
  }

  // The final held-out evaluation, side-by-side views, the camera plot and the report page.
  void EvaluateAndReport() {
    MetricsRow row;
    row.step = model_->step();
    row.wall_seconds = checkpoint_seconds_;
    row.train_psnr = recent_count_ ? recent_psnr_sum_ / recent_count_
                                   : (report_.rows().empty() ? 0 : report_.rows().back().train_psnr);
    std::printf("Model at the end: %s\n", model_->Describe().c_str());
    TrainingSummary summary;
    summary.scene = SceneLine(loaded_);
    summary.curve_description = curve_.Description();
    summary.training_end = training_end_;
    std::printf("Training ended: %s\n", training_end_.c_str());
    summary.stages = {{"loading", load_seconds_}, {"training", checkpoint_seconds_ - time_offset_ - load_seconds_}};
    if (bake_seconds_ > 0) summary.stages.push_back({"preparing for rendering", bake_seconds_});
    if (curve_.empty()) {
      std::printf("Trained %lld steps in %.1f s; no held-out views to evaluate\n",
                  static_cast<long long>(model_->step()), checkpoint_seconds_);
    } else {
      EvaluateHeldOut(&row, &summary);
    }
    report_.Add(row);
    report_.Write();
    summary.peak_memory_gib = PeakMemoryGiB();
    std::printf("Peak memory: %.2f GiB\n", summary.peak_memory_gib);
    const RefinedCamerasReport cameras = WriteRefinedCameras(args_.out_dir, loaded_, *model_);
    if (!cameras.folder.empty()) std::printf("%s\n", DescribeRefinedCameras(cameras).c_str());
    const auto region = SamplingRegionBounds(loaded_.prepared, config_);
    WriteCameraPlot((report_dir_ / "cameras.png").string(), loaded_.prepared, region.first, region.second);
    WriteTrainingSummary(args_.out_dir, summary);
    const std::string page = (report_dir_ / "index.html").string();
    WriteReportPage(page, TrainingReportPage(args_.out_dir, report_dir_.string()));
    std::printf("Final checkpoint: %s\nReport: %s\n", final_path_.c_str(), page.c_str());
  }

 private:
  double Now() const { return Seconds(process_start_); }

  LoadedScene Load() {
    std::fprintf(stderr, "[train] loading %s\n", args_.data_dir.c_str());
    LoadedScene loaded = LoadSceneForTraining(args_.data_dir, config_, /*load_images=*/true);
    config_ = SceneConfig(loaded.prepared);
    // The output folder is made only once the inputs have loaded: a failed start leaves nothing.
    EnsureWritableFolder(args_.out_dir);
    lock_ = std::make_unique<FolderLock>(args_.out_dir, "nerf train");
    ReportSetup(loaded, config_, args_.out_dir);
    // config.json always describes the newest checkpoint in the folder: a new run writes it now (its
    // checkpoints follow), a resumed one with its first checkpoint.
    config_text_ = ConfigToJson(config_).dump(2) + "\n";
    if (!args_.resume) WriteStringAtomically(config_path_, config_text_);
    return loaded;
  }

  // The run's configuration on its scene: a new run's with the scene's presets; a resumed run's as
  // its checkpoint trained, with the new budget.
  PipelineConfig SceneConfig(const PreparedScene& scene) const {
    if (!args_.resume) return BuildConfig(args_, scene);
    PipelineConfig config = resumed_info_.ConfigFor(scene);
    ApplyOverrides(args_.overrides, &config);
    config.Check();
    return config;
  }

  void Save(const std::string& path) {
    Checkpoint checkpoint;
    checkpoint.SetBytes(Checkpoint::kConfigKey, metadata_);
    model_->SaveState(&checkpoint);
    SaveCheckpoint(path, checkpoint);
    WriteStringAtomically(config_path_, config_text_);
    saved_step_ = model_->step();
  }

  // A row of the curve: the mean training PSNR since the last row and, when due, the estimate
  // (returned; NaN without one).
  double AddRow(double step_psnr, double now, bool with_estimate) {
    MetricsRow row;
    row.step = model_->step();
    row.train_psnr = recent_count_ ? recent_psnr_sum_ / recent_count_ : step_psnr;
    recent_psnr_sum_ = 0;
    recent_count_ = 0;
    row.wall_seconds = time_offset_ + now;
    if (with_estimate) curve_.Estimate(*model_, now, &row);
    report_.Add(row);
    report_.Write();
    return with_estimate ? row.heldout_psnr : std::nan("");
  }

  bool Stopped(Progress* progress) {
    Save(last_path_);
    progress->Finish("stopped");
    std::printf("Stopped at step %lld; checkpoint saved to %s (continue with --resume)\n",
                static_cast<long long>(model_->step()), last_path_.c_str());
    report_.Write();
    return false;
  }

  [[noreturn]] void RefuseNonFiniteStep(const StepStats& stats, Progress* progress) {
    progress->Finish("stopped");
    report_.Write();
    throw InputError(StrCat(
        "training stopped at step ", model_->step() + 1, ": the ", stats.non_finite,
        " became non-finite (NaN or infinite); the parameters were not updated and nothing was saved from this ",
        "step. ", saved_step_ >= 0 ? StrCat("The last good checkpoint is ", last_path_, " (step ", saved_step_, ").")
                                   : std::string("No checkpoint had been written yet."),
        " Try a lower learning rate."));
  }

  void EvaluateHeldOut(MetricsRow* row, TrainingSummary* summary) {
    // The estimate once more on the final model, beside the full figure: what the subset's
    // sampling alone contributes to the gap between the curve and `nerf eval`.
    MetricsRow last_estimate = *row;
    curve_.Estimate(*model_, checkpoint_seconds_, &last_estimate, /*progression=*/false);
    report_.Add(last_estimate);
    const HeldOutMetrics final_metrics = curve_.Final(*model_, checkpoint_seconds_, row, summary);
    std::printf("Held-out estimate on the final model: PSNR %.2f dB, SSIM %.4f (full images: %.2f dB, %.4f)\n",
                last_estimate.heldout_psnr, last_estimate.heldout_ssim, final_metrics.psnr, final_metrics.ssim);
    summary->stages.push_back({"final evaluation", final_metrics.seconds});
    std::printf("Trained %lld steps in %.1f s; held-out PSNR %.2f dB, SSIM %.4f over %zu view(s) (%.1f s to evaluate)\n",
                static_cast<long long>(model_->step()), checkpoint_seconds_, final_metrics.psnr, final_metrics.ssim,
                curve_.n_views(), final_metrics.seconds);
  }

  const TrainArgs& args_;
  const Clock::time_point process_start_;
  const std::string last_path_, final_path_, config_path_;
  const fs::path report_dir_;
  Checkpoint resumed_;
  CheckpointInfo resumed_info_;
  PipelineConfig config_;  // set twice: to load the scene, then with its presets (SceneConfig)
  std::string config_text_;
  std::unique_ptr<FolderLock> lock_;  // taken by Load, before anything is written; before loaded_
  LoadedScene loaded_;
  std::unique_ptr<TrainableModel> model_;
  const double load_seconds_;
  TrainingReport report_;
  HeldOutCurve curve_;
  const std::string metadata_;
  double time_offset_ = 0, checkpoint_seconds_ = 0, bake_seconds_ = 0;
  int64_t saved_step_ = -1;  // of the last checkpoint written
  std::string training_end_;  // what ended training: the budget, or the flat curve and why
  double recent_psnr_sum_ = 0;  // training PSNR since the last row of the curve
  int recent_count_ = 0;
};

}  // namespace

int RunTrain(const TrainArgs& args, Clock::time_point process_start) {
  if (args.resume) RefuseOverridesOnResume(args.overrides);
  RefuseOutputInsideInput(args.out_dir, args.data_dir);
  TrainingRun run(args, process_start);
  if (!run.Train()) return StopExitCode();  // stopped by a signal: --resume continues
  try {
    run.EvaluateAndReport();
  } catch (const EvaluationStopped&) {
    std::printf("Stopped during the final evaluation; the trained model is saved: %s (nerf eval gives its figures)\n",
                (fs::path(args.out_dir) / "final.ckpt").string().c_str());
    return StopExitCode();
  }
  return 0;
}

}  // namespace nerf
