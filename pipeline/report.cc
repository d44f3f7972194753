#include "pipeline/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

TrainingReport::TrainingReport(const std::string& report_dir) : dir_(report_dir) {
  fs::create_directories(dir_);
}

void TrainingReport::Add(const MetricsRow& row) { rows_.push_back(row); }

const char* HeldOutMeasureName(HeldOutMeasure measure) {
  switch (measure) {
    case HeldOutMeasure::kNone: return "";
    case HeldOutMeasure::kEstimate: return "subset";
    case HeldOutMeasure::kFull: return "full";
  }
  return "";
}

namespace {

constexpr const char* kCsvHeader = "step,wall_seconds,train_psnr,heldout_psnr,heldout_ssim,heldout_measured_on";

HeldOutMeasure ParseMeasure(const std::string& text, const std::string& path) {
  if (text.empty()) return HeldOutMeasure::kNone;
  if (text == "subset") return HeldOutMeasure::kEstimate;
  if (text == "full") return HeldOutMeasure::kFull;
  throw InputError(StrCat(path, ": unknown held-out measure '", text, "'"));
}

}  // namespace

void TrainingReport::LoadExisting() {
  const fs::path path = fs::path(dir_) / "metrics.csv";
  if (!fs::exists(path)) return;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  CheckInput(line == kCsvHeader, path.string(), "has an unknown header; cannot continue it");
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string step, wall, train, heldout, ssim, measure;
    std::getline(fields, step, ',');
    std::getline(fields, wall, ',');
    std::getline(fields, train, ',');
    std::getline(fields, heldout, ',');
    std::getline(fields, ssim, ',');
    std::getline(fields, measure, ',');
    try {
      MetricsRow row;
      row.step = std::stoll(step);
      row.wall_seconds = std::stod(wall);
      row.train_psnr = std::stod(train);
      row.heldout_psnr = heldout.empty() ? -1 : std::stod(heldout);
      row.heldout_ssim = ssim.empty() ? -1 : std::stod(ssim);
      row.measure = ParseMeasure(measure, path.string());
      rows_.push_back(row);
    } catch (const std::logic_error&) {
      throw InputError(StrCat(path.string(), ": malformed row '", line, "'"));
    }
  }
}

void TrainingReport::Write() const {
  std::ostringstream csv;
  csv << kCsvHeader << "\n";
  for (const MetricsRow& row : rows_) {
    csv << row.step << "," << row.wall_seconds << "," << row.train_psnr << ",";
    if (row.heldout_psnr >= 0) csv << row.heldout_psnr;
    csv << ",";
    if (row.heldout_ssim >= 0) csv << row.heldout_ssim;
    csv << "," << HeldOutMeasureName(row.measure) << "\n";
  }
  WriteStringAtomically((fs::path(dir_) / "metrics.csv").string(), csv.str());
  WritePsnrPlot((fs::path(dir_) / "psnr_vs_time.png").string(), rows_, "PSNR vs wall-clock time");
}

namespace {

// One panel of the plot: series of (minutes, value) in the rectangle `area` of the canvas.
struct Series {
  std::vector<std::pair<double, double>> points;
  std::vector<bool> full;  // per point: a full evaluation (drawn as a square), else an estimate
  cv::Scalar colour;
  std::string label;
  int thickness = 1;
  bool markers = false;
};

void DrawPanel(cv::Mat* canvas, const cv::Rect& area, double max_minutes, const std::vector<Series>& series,
               const std::string& y_label, double y_step, bool x_labels) {
  double lo = 1e9, hi = -1e9;
  for (const Series& s : series) {
    for (const auto& [minutes, value] : s.points) lo = std::min(lo, value), hi = std::max(hi, value);
  }
  if (lo > hi) lo = 0, hi = y_step;
  lo = std::floor(lo / y_step) * y_step;
  hi = std::max(lo + y_step, std::ceil(hi / y_step) * y_step);
  auto to_pixel = [&](double minutes, double value) {
    return cv::Point(area.x + static_cast<int>(area.width * minutes / max_minutes),
                     area.y + area.height - static_cast<int>(area.height * (value - lo) / (hi - lo)));
  };
  const cv::Scalar black(0, 0, 0), grey(210, 210, 210);
  for (double v = lo; v <= hi + 1e-9 * y_step; v += y_step) {
    cv::line(*canvas, to_pixel(0, v), to_pixel(max_minutes, v), grey, 1);
    std::ostringstream label;
    label << v;
    cv::putText(*canvas, label.str(), to_pixel(0, v) + cv::Point(-55, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
  }
  const double tick = max_minutes > 20 ? 5 : max_minutes > 5 ? 1 : max_minutes > 1 ? 0.5 : 0.1;
  for (double m = 0; m <= max_minutes + 1e-9; m += tick) {
    cv::line(*canvas, to_pixel(m, lo), to_pixel(m, lo) + cv::Point(0, 5), black, 1);
    if (!x_labels) continue;
    std::ostringstream label;
    label << m;
    cv::putText(*canvas, label.str(), to_pixel(m, lo) + cv::Point(-10, 22), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
  }
  cv::rectangle(*canvas, area, black, 1);
  cv::putText(*canvas, y_label, cv::Point(area.x - 60, area.y - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  int legend_y = area.y + area.height - 12 - 20 * (static_cast<int>(series.size()) - 1);
  for (const Series& s : series) {
    std::vector<cv::Point> line;
    for (const auto& [minutes, value] : s.points) line.push_back(to_pixel(minutes, value));
    if (line.size() > 1) cv::polylines(*canvas, line, false, s.colour, s.thickness, cv::LINE_AA);
    for (size_t k = 0; k < line.size() && s.markers; ++k) {
      if (s.full[k]) {
        cv::rectangle(*canvas, line[k] - cv::Point(5, 5), line[k] + cv::Point(5, 5), s.colour, cv::FILLED);
      } else {
        cv::circle(*canvas, line[k], 4, s.colour, 1, cv::LINE_AA);
      }
    }
    cv::putText(*canvas, s.label, cv::Point(area.x + area.width - 330, legend_y), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                s.colour, 1, cv::LINE_AA);
    legend_y += 20;
  }
}

}  // namespace

void WritePsnrPlot(const std::string& path, const std::vector<MetricsRow>& rows, const std::string& title) {
  const int width = 900, height = 720, left = 80, right = 30;
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double max_minutes = 1e-6;
  for (const MetricsRow& row : rows) max_minutes = std::max(max_minutes, row.wall_seconds / 60.0);
  Series train{{}, {}, cv::Scalar(200, 120, 40), "train (batch, mean since the last row)", 1, false};
  Series psnr{{}, {}, cv::Scalar(30, 30, 220), "held-out: o subset estimate, # full images", 2, true};
  Series ssim{{}, {}, cv::Scalar(30, 140, 30), "held-out SSIM: o subset estimate, # full images", 2, true};
  for (const MetricsRow& row : rows) {
    const double minutes = row.wall_seconds / 60;
    if (std::isfinite(row.train_psnr) && row.train_psnr > 0) train.points.emplace_back(minutes, row.train_psnr);
    if (row.heldout_psnr >= 0) {
      psnr.points.emplace_back(minutes, row.heldout_psnr);
      psnr.full.push_back(row.measure == HeldOutMeasure::kFull);
    }
    if (row.heldout_ssim >= 0) {
      ssim.points.emplace_back(minutes, row.heldout_ssim);
      ssim.full.push_back(row.measure == HeldOutMeasure::kFull);
    }
  }
  cv::putText(canvas, title, cv::Point(left + 150, 30), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  DrawPanel(&canvas, cv::Rect(left, 60, width - left - right, 360), max_minutes, {train, psnr}, "PSNR (dB)", 5, false);
  if (!ssim.points.empty()) {
    DrawPanel(&canvas, cv::Rect(left, 470, width - left - right, 180), max_minutes, {ssim}, "SSIM", 0.1, true);
  }
  cv::putText(canvas, "wall-clock minutes since start", cv::Point(width / 2 - 130, height - 15), cv::FONT_HERSHEY_SIMPLEX,
              0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  WriteFileAtomically(path, [&](const std::string& temp) {
    if (!cv::imwrite(temp, canvas)) throw InputError(StrCat(path, ": cannot write plot"));
  });
}

Image SideBySide(const Image& left, const Image& right) {
  Image out(left.width + right.width, std::max(left.height, right.height), 3);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      const Image& source = x < left.width ? left : right;
      const int sx = x < left.width ? x : x - left.width;
      if (y >= source.height) continue;
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = source.at(sx, y, std::min(c, source.channels - 1));
    }
  }
  return out;
}

}  // namespace nerf
