// Progress of long work on stderr: "label done/total rate ETA extra", redrawn in place on a terminal,
// one line every few seconds otherwise (logs, CI).
#ifndef PIPELINE_PROGRESS_H_
#define PIPELINE_PROGRESS_H_

#include <chrono>
#include <string>

namespace nerf {

class Progress {
 public:
  // total <= 0: unknown; then `budget_seconds` (if > 0) gives the ETA.
  Progress(std::string label, double total, std::string unit, double budget_seconds = 0);
  void Update(double done, const std::string& extra = "");
  void Finish(const std::string& extra = "");
  // A line of its own, between progress lines: "[label] text".
  void Note(const std::string& text);

 private:
  std::string label_, unit_;
  double total_, budget_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_;
};

std::string FormatDuration(double seconds);

}  // namespace nerf

#endif  // PIPELINE_PROGRESS_H_
