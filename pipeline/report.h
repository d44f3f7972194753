// The error-versus-run-time report of a training run: report/metrics.csv (one row per log point:
// step, wall seconds since process start, train PSNR, held-out PSNR and SSIM where evaluated, and
// how they were measured) and report/psnr_vs_time.png, rewritten atomically as rows arrive.
#ifndef PIPELINE_REPORT_H_
#define PIPELINE_REPORT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "datasets/image.h"

namespace nerf {

// How a row's held-out figures were measured.
enum class HeldOutMeasure {
  kNone,      // not evaluated at this row
  kEstimate,  // HeldOutEstimator: a fixed pixel subset of every held-out view
  kFull,      // full images of every held-out view: what `nerf eval` reports
};
const char* HeldOutMeasureName(HeldOutMeasure measure);

struct MetricsRow {
  int64_t step = 0;
  double wall_seconds = 0;
  double train_psnr = 0;
  double heldout_psnr = -1;  // < 0: not evaluated at this row
  double heldout_ssim = -1;
  HeldOutMeasure measure = HeldOutMeasure::kNone;
};

class TrainingReport {
 public:
  explicit TrainingReport(const std::string& report_dir);
  void Add(const MetricsRow& row);
  // Reads an existing metrics.csv (for --resume).
  void LoadExisting();
  void Write() const;
  const std::vector<MetricsRow>& rows() const { return rows_; }

 private:
  std::string dir_;
  std::vector<MetricsRow> rows_;
};

// A PNG plot of PSNR (y) against wall-clock minutes (x), one or two series.
void WritePsnrPlot(const std::string& path, const std::vector<MetricsRow>& rows, const std::string& title);

// Side by side: rendered | ground truth.
Image SideBySide(const Image& left, const Image& right);

}  // namespace nerf

#endif  // PIPELINE_REPORT_H_
