// The held-out curve of a training run (pipeline/train_command.cc): estimates while training, the
// report's progression strip, and the full evaluation at the end.
#ifndef PIPELINE_HELDOUT_CURVE_H_
#define PIPELINE_HELDOUT_CURVE_H_

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "datasets/image.h"
#include "nerf/models/model.h"
#include "pipeline/config.h"
#include "pipeline/heldout_eval.h"
#include "pipeline/progress.h"
#include "pipeline/report.h"
#include "pipeline/run_summary.h"
#include "util/error.h"

namespace nerf {

// The held-out curve of a run: estimates while training (HeldOutEstimator, the same views and
// metrics as `nerf eval` on a fixed pixel subset), renders of the first held-out view near 1, 2 and
// 5 minutes (or a quarter and a half of a shorter budget) for the report's progression strip, and
// the full evaluation at the end.
class HeldOutCurve {
 public:
  HeldOutCurve(const PreparedScene& scene, const PipelineConfig& config, const std::filesystem::path& report_dir)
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
      WriteImage((report_dir_ / file).string(),
                 SideBySide(model.Render(view.camera, view.world_from_cam).rgb, view.rgb));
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
      const std::string file = "heldout_" + std::filesystem::path(view.name).stem().string() + ".png";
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
  std::filesystem::path report_dir_;
  std::vector<int> views_;
  std::unique_ptr<HeldOutEstimator> estimator_;
  double last_ = 0, last_cost_ = 0;
  std::vector<double> strip_marks_;  // seconds of the progression strip's renders
  size_t strip_next_ = 0;
  std::vector<std::pair<std::string, std::string>> progression_;  // (caption, file)
};

}  // namespace nerf

#endif  // PIPELINE_HELDOUT_CURVE_H_
