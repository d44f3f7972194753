// What a training run leaves for its report page: OUT/report/summary.json (held-out figures per
// view, the progression strip, time per stage, peak memory, how the curve was measured), read
// with OUT/setup.json to build the page of `nerf train` and, with the poses and video, of `nerf run`.
#ifndef PIPELINE_RUN_SUMMARY_H_
#define PIPELINE_RUN_SUMMARY_H_

#include <string>
#include <vector>

#include "pipeline/report_page.h"

namespace nerf {

struct TrainingSummary {
  std::string scene;             // one line: kind, format, resolution, views
  std::string curve_description;
  std::string training_end;  // what ended training: its budget, or the flat held-out curve and why
  std::vector<std::pair<std::string, std::string>> progression;  // (caption, file in report/)
  std::vector<HeldOutView> held_out;                             // images: files in report/
  double held_out_psnr = -1, held_out_ssim = -1;
  std::vector<StageTime> stages;
  double peak_memory_gib = 0;
};

void WriteTrainingSummary(const std::string& train_dir, const TrainingSummary& summary);

// The page of a training run in `train_dir`, its links relative to a page in `page_dir`.
ReportPage TrainingReportPage(const std::string& train_dir, const std::string& page_dir);

// Peak resident memory of this process so far.
double PeakMemoryGiB();

}  // namespace nerf

#endif  // PIPELINE_RUN_SUMMARY_H_
