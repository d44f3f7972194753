#include "pipeline/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace nerf {

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const int s = static_cast<int>(seconds + 0.5);
  char buffer[32];
  if (s >= 3600) {
    std::snprintf(buffer, sizeof(buffer), "%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%d:%02d", s / 60, s % 60);
  }
  return buffer;
}

Progress::Progress(std::string label, double total, std::string unit, double budget_seconds)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), budget_(budget_seconds),
      tty_(isatty(STDERR_FILENO)), start_(std::chrono::steady_clock::now()), last_(start_) {}

void Progress::Update(double done, const std::string& extra) {
  const auto now = std::chrono::steady_clock::now();
  const double since_last = std::chrono::duration<double>(now - last_).count();
  if (since_last < (tty_ ? 0.25 : 5.0)) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = done / std::max(1e-9, elapsed);
  const double eta = total_ > 0 ? (total_ - done) / std::max(1e-9, rate)
                                : (budget_ > 0 ? budget_ - elapsed : NAN);
  char count[64];
  if (total_ > 0) {
    std::snprintf(count, sizeof(count), "%.0f/%.0f", done, total_);
  } else {
    std::snprintf(count, sizeof(count), "%.0f", done);
  }
  std::fprintf(stderr, "%s[%s] %s %s  %.2f %s/s  elapsed %s  ETA %s  %s%s", tty_ ? "\r\033[K" : "",
               label_.c_str(), count, unit_.c_str(), rate, unit_.c_str(), FormatDuration(elapsed).c_str(),
               FormatDuration(eta).c_str(), extra.c_str(), tty_ ? "" : "\n");
  std::fflush(stderr);
}

void Progress::Note(const std::string& text) {
  std::fprintf(stderr, "%s[%s] %s\n", tty_ ? "\r\033[K" : "", label_.c_str(), text.c_str());
  std::fflush(stderr);
}

void Progress::Finish(const std::string& extra) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "%s[%s] done in %s  %s\n", tty_ ? "\r\033[K" : "", label_.c_str(),
               FormatDuration(elapsed).c_str(), extra.c_str());
}

}  // namespace nerf
