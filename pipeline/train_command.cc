#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "nerf/model.h"
#include "pipeline/commands.h"
#include "pipeline/config.h"
#include "pipeline/heldout_eval.h"
#include "pipeline/progress.h"
#include "pipeline/report.h"
#include "pipeline/report_page.h"
#include "pipeline/run_summary.h"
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
  if (!o.contract.empty()) config.contract = o.contract;
  if (o.downsample >= 0) config.llff_downsample = o.downsample;
  if (o.half_res) config.blender_half_res = true;
  if (o.seed >= 0) config.seed = static_cast<uint64_t>(o.seed);
  config.fast.seed = config.nerf_train.seed = config.seed;
  if (config.minutes <= 0 && config.steps <= 0) config.minutes = 10;  // stated in --help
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

// The held-out curve of a run: estimates while training (HeldOutEstimator, the same views and
// metrics as `nerf eval` on a fixed pixel subset), renders of the first held-out view near 1, 2 and
// 5 minutes (or a quarter and a half of a shorter budget) for the report's progression strip, and
// the full evaluation at the end.
class HeldOutCurve {
 public:
  HeldOutCurve(const PreparedScene& scene, const PipelineConfig& config, const fs::path& report_dir)
      : scene_(scene), config_(config), report_dir_(report_dir), views_(scene.ViewsInSplit(Split::kTest)) {
    if (config.eval_views > 0 && static_cast<int>(views_.size()) > config.eval_views) views_.resize(config.eval_views);
    estimator_ = std::make_unique<HeldOutEstimator>(scene, views_, config.seed);
    // The strip at 1, 2 and 5 minutes; a run too short for two of them gets a quarter and a half of
    // its budget instead.
    const double budget = 60 * config.minutes;
    for (double seconds : {60.0, 120.0, 300.0}) {
      if (budget <= 0 || seconds < 0.9 * budget) strip_marks_.push_back(seconds);
    }
    if (budget > 0 && strip_marks_.size() < 2) strip_marks_ = {std::round(budget / 4), std::round(budget / 2)};
  }
  bool empty() const { return views_.empty(); }
  size_t n_views() const { return views_.size(); }
  std::string Description() const {
    return empty() ? "no held-out views: the scene holds none out (the curve shows training PSNR only)"
                   : estimator_->Description() + "; the last point: full images (as nerf eval)";
  }
  // Every eval_every_seconds, but never more often than keeps the estimates under ~3 % of the run.
  bool Due(double now) const {
    if (empty()) return false;
    if (strip_next_ < strip_marks_.size() && now >= strip_marks_[strip_next_]) return true;
    return now - last_ >= std::max(config_.eval_every_seconds, 30.0 * last_cost_);
  }
  // `progression`: also render the strip's view once the run passes its next mark.
  void Estimate(const TrainableModel& model, double now, MetricsRow* row, bool progression = true) {
    const HeldOutMetrics metrics = estimator_->Evaluate(model);
    row->heldout_psnr = metrics.psnr;
    row->heldout_ssim = metrics.ssim;
    row->measure = HeldOutMeasure::kEstimate;
    last_cost_ = metrics.seconds;
    if (progression && strip_next_ < strip_marks_.size() && now >= strip_marks_[strip_next_]) {
      while (strip_next_ < strip_marks_.size() && now >= strip_marks_[strip_next_]) ++strip_next_;
      const PreparedView& view = scene_.views[views_.front()];
      const std::string file = StrCat("progress_", static_cast<int>(std::lround(now)), "s.png");
      WriteImage((report_dir_ / file).string(), SideBySide(model.Render(view.camera, view.world_from_cam).rgb, view.rgb));
      progression_.emplace_back(StrCat(view.name, " at ", FormatDuration(now), " (step ", model.step(), ")"), file);
    }
    last_ = now + metrics.seconds;
  }
  // Full images of every held-out view, written beside their photos, into the summary.
  HeldOutMetrics Final(const TrainableModel& model, double now, MetricsRow* row, TrainingSummary* summary) const {
    std::vector<Image> rendered;
    const HeldOutMetrics metrics = EvaluateFull(model, scene_, views_, &rendered);
    for (size_t k = 0; k < views_.size(); ++k) {
      const PreparedView& view = scene_.views[views_[k]];
      const std::string file = "heldout_" + fs::path(view.name).stem().string() + ".png";
      WriteImage((report_dir_ / file).string(), SideBySide(rendered[k], view.rgb));
      summary->held_out.push_back({view.name, file, metrics.view_psnr[k], metrics.view_ssim[k]});
    }
    summary->progression = progression_;
    summary->progression.emplace_back(
        StrCat(scene_.views[views_.front()].name, " at the end, ", FormatDuration(now), " (step ", model.step(), ")"),
        summary->held_out.front().image);
    summary->held_out_psnr = metrics.psnr;
    summary->held_out_ssim = metrics.ssim;
    row->heldout_psnr = metrics.psnr;
    row->heldout_ssim = metrics.ssim;
    row->measure = HeldOutMeasure::kFull;
    return metrics;
  }

 private:
  const PreparedScene& scene_;
  const PipelineConfig& config_;
  fs::path report_dir_;
  std::vector<int> views_;
  std::unique_ptr<HeldOutEstimator> estimator_;
  double last_ = 0, last_cost_ = 0;
  std::vector<double> strip_marks_;  // seconds of the progression strip's renders
  size_t strip_next_ = 0;
  std::vector<std::pair<std::string, std::string>> progression_;  // (caption, file)
};

}  // namespace

// --resume continues the checkpoint's run: only its budget may change.
void RefuseOverridesOnResume(const ConfigOverrides& o) {
  std::vector<std::string> given;
  if (!o.config_file.empty()) given.push_back("--config");
  if (!o.model.empty()) given.push_back("--model");
  if (!o.ndc.empty()) given.push_back("--ndc");
  if (!o.white_background.empty()) given.push_back("--white-bkgd");
  if (!o.contract.empty()) given.push_back("--contract");
  if (o.downsample >= 0) given.push_back("--downsample");
  if (o.half_res) given.push_back("--half-res");
  if (o.seed >= 0) given.push_back("--seed");
  if (given.empty()) return;
  std::string list;
  for (const std::string& flag : given) list += (list.empty() ? "" : ", ") + flag;
  throw InputError(StrCat("--resume continues the checkpoint's run with its configuration; only --minutes or --steps "
                          "may change, but ", list, " was given. Start a new run in another folder instead."));
}

int RunTrain(const TrainArgs& args, Clock::time_point process_start) {
  if (args.resume) RefuseOverridesOnResume(args.overrides);
  RefuseOutputInsideInput(args.out_dir, args.data_dir);
  const std::string last_path = (fs::path(args.out_dir) / "last.ckpt").string();
  const std::string final_path = (fs::path(args.out_dir) / "final.ckpt").string();

  PipelineConfig config;
  Checkpoint resumed;
  if (args.resume) {
    CheckInput(fs::exists(last_path), last_path, "no checkpoint to resume from");
    resumed = LoadCheckpoint(last_path);
    const CheckpointInfo info = ParseCheckpointMetadata(resumed, last_path);
    config = info.config;
    if (args.overrides.minutes >= 0) config.minutes = args.overrides.minutes, config.steps = 0;
    if (args.overrides.steps >= 0) config.steps = args.overrides.steps, config.minutes = 0;
    config.Check();
    std::printf("Resuming from %s: step %lld of the run on %s; budget %s\n", last_path.c_str(),
                static_cast<long long>(resumed.step), info.data_dir.c_str(),
                config.steps > 0 ? StrCat(config.steps, " steps in all").c_str()
                                 : StrCat(config.minutes, " more minutes").c_str());
    // The previous run's final checkpoint is kept, under a name that says it is not this run's.
    if (fs::exists(final_path)) {
      const fs::path kept = fs::path(args.out_dir) / StrCat("final_step", LoadCheckpoint(final_path).step, ".ckpt");
      fs::rename(final_path, kept);
      std::printf("The previous final checkpoint is kept as %s\n", kept.string().c_str());
    }
  } else {
    // The data format picks the seed model's defaults (nerf-pytorch's fern or lego config).
    const SceneFormat format = DetectSceneFormat(args.data_dir);
    config = BuildConfig(args.overrides, format == SceneFormat::kBlender ? SceneKind::kSynthetic
                                                                         : SceneKind::kForwardFacing);
  }

  std::fprintf(stderr, "[train] loading %s\n", args.data_dir.c_str());
  LoadedScene loaded = LoadSceneForTraining(args.data_dir, config, /*load_images=*/true);
  // The output folder is made only once the inputs have loaded: a failed start leaves nothing.
  EnsureWritableFolder(args.out_dir);
  ReportSetup(loaded, config, args.out_dir);
  // config.json always describes the newest checkpoint in the folder: a new run writes it now (its
  // checkpoints follow), a resumed one with its first checkpoint.
  const std::string config_path = (fs::path(args.out_dir) / "config.json").string();
  const std::string config_text = ConfigToJson(config).dump(2) + "\n";
  if (!args.resume) WriteStringAtomically(config_path, config_text);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeModel(config, &scene);
  const double load_seconds = Seconds(process_start);
  if (args.resume) model->LoadState(resumed);
  std::printf("Model: %s\n", model->Describe().c_str());
  std::fflush(stdout);

  const fs::path report_dir = fs::path(args.out_dir) / "report";
  TrainingReport report(report_dir.string());
  HeldOutCurve curve(scene, config, report_dir);
  std::printf("Held-out curve: %s\n", curve.Description().c_str());
  if (args.resume) report.LoadExisting();
  const double time_offset = report.rows().empty() ? 0.0 : report.rows().back().wall_seconds;
  const std::string metadata = CheckpointMetadata(config, loaded);
  int64_t saved_step = args.resume ? model->step() : -1;  // of the last checkpoint written
  auto save = [&](const std::string& path) {
    Checkpoint checkpoint;
    checkpoint.config_json = metadata;
    model->SaveState(&checkpoint);
    SaveCheckpoint(path, checkpoint);
    WriteStringAtomically(config_path, config_text);
    saved_step = model->step();
  };

  const double budget_seconds = config.minutes * 60.0;
  const int64_t target_steps = config.steps;
  Progress progress("train", target_steps > 0 ? static_cast<double>(target_steps - model->step()) : 0, "steps",
                    budget_seconds > 0 ? budget_seconds - Seconds(process_start) : 0);
  const int64_t first_step = model->step();
  double last_checkpoint = Seconds(process_start), last_row = last_checkpoint;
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
    if (!stats.non_finite.empty()) {
      progress.Finish("stopped");
      report.Write();
      throw InputError(StrCat(
          "training stopped at step ", model->step() + 1, ": the ", stats.non_finite,
          " became non-finite (NaN or infinite); the parameters were not updated and nothing was saved from this ",
          "step. ", saved_step >= 0 ? StrCat("The last good checkpoint is ", last_path, " (step ", saved_step, ").")
                                    : std::string("No checkpoint had been written yet."),
          " Try a lower learning rate."));
    }
    last_step_seconds = Seconds(process_start) - step_start;
    if (std::isfinite(stats.psnr)) {
      recent_psnr_sum += stats.psnr;
      ++recent_count;
    }
    const double now = Seconds(process_start);
    char extra[96];
    std::snprintf(extra, sizeof(extra), "step %lld  train PSNR %.2f", static_cast<long long>(model->step()), stats.psnr);
    progress.Update(static_cast<double>(model->step() - first_step), extra);
    const bool eval_due = curve.Due(now);
    if (eval_due || now - last_row >= 10.0) {
      MetricsRow row;
      row.step = model->step();
      row.train_psnr = recent_count ? recent_psnr_sum / recent_count : stats.psnr;
      recent_psnr_sum = 0;
      recent_count = 0;
      row.wall_seconds = time_offset + now;
      if (eval_due) curve.Estimate(*model, now, &row);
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
  std::printf("Model at the end: %s\n", model->Describe().c_str());
  TrainingSummary summary;
  summary.scene = SceneLine(loaded);
  summary.curve_description = curve.Description();
  summary.stages = {{"loading", load_seconds}, {"training", checkpoint_seconds - time_offset - load_seconds}};
  if (curve.empty()) {
    std::printf("Trained %lld steps in %.1f s; no held-out views to evaluate\n", static_cast<long long>(model->step()),
                checkpoint_seconds);
  } else {
    // The estimate once more on the final model, beside the full figure: what the subset's
    // sampling alone contributes to the gap between the curve and `nerf eval`.
    MetricsRow last_estimate = row;
    curve.Estimate(*model, checkpoint_seconds, &last_estimate, /*progression=*/false);
    report.Add(last_estimate);
    const HeldOutMetrics final_metrics = curve.Final(*model, checkpoint_seconds, &row, &summary);
    std::printf("Held-out estimate on the final model: PSNR %.2f dB, SSIM %.4f (full images: %.2f dB, %.4f)\n",
                last_estimate.heldout_psnr, last_estimate.heldout_ssim, final_metrics.psnr, final_metrics.ssim);
    summary.stages.push_back({"final evaluation", final_metrics.seconds});
    std::printf("Trained %lld steps in %.1f s; held-out PSNR %.2f dB, SSIM %.4f over %zu view(s) (%.1f s to evaluate)\n",
                static_cast<long long>(model->step()), checkpoint_seconds, final_metrics.psnr, final_metrics.ssim,
                curve.n_views(), final_metrics.seconds);
  }
  report.Add(row);
  report.Write();
  summary.peak_memory_gib = PeakMemoryGiB();
  std::printf("Peak memory: %.2f GiB\n", summary.peak_memory_gib);
  const auto region = SamplingRegionBounds(scene, config);
  WriteCameraPlot((report_dir / "cameras.png").string(), scene, region.first, region.second);
  WriteTrainingSummary(args.out_dir, summary);
  const std::string page = (report_dir / "index.html").string();
  WriteReportPage(page, TrainingReportPage(args.out_dir, report_dir.string()));
  std::printf("Final checkpoint: %s\nReport: %s\n", final_path.c_str(), page.c_str());
  return 0;
}

}  // namespace nerf
