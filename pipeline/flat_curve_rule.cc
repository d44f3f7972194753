#include "pipeline/flat_curve_rule.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace nerf {

FlatCurveRule::FlatCurveRule(double window_minutes, double min_gain_db)
    : window_seconds_(60 * window_minutes), min_gain_db_(min_gain_db) {}

void FlatCurveRule::Restart() { points_.clear(); }

bool FlatCurveRule::Add(double seconds, double psnr) {
  if (window_seconds_ <= 0 || !std::isfinite(psnr)) return false;
  points_.push_back({seconds, psnr});
  const double window_start = seconds - window_seconds_;
  double best_before = -std::numeric_limits<double>::infinity(), best_recent = best_before;
  for (const Point& p : points_) {
    if (p.seconds <= window_start) {
      best_before = std::max(best_before, p.psnr);
    } else {
      best_recent = std::max(best_recent, p.psnr);
    }
  }
  if (!std::isfinite(best_before) || best_recent - best_before >= min_gain_db_) return false;
  char text[320];
  std::snprintf(text, sizeof(text),
                "the held-out estimate gained %+.2f dB in the last %g minutes (best %.2f dB against %.2f before "
                "them; under %g dB: stop_when_flat_minutes %g, stop_when_flat_db %g)",
                best_recent - best_before, window_seconds_ / 60, best_recent, best_before, min_gain_db_,
                window_seconds_ / 60, min_gain_db_);
  reason_ = text;
  return true;
}

}  // namespace nerf
