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

void TrainingReport::LoadExisting() {
  const fs::path path = fs::path(dir_) / "metrics.csv";
  if (!fs::exists(path)) return;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string step, wall, train, heldout;
    std::getline(fields, step, ',');
    std::getline(fields, wall, ',');
    std::getline(fields, train, ',');
    std::getline(fields, heldout, ',');
    try {
      MetricsRow row;
      row.step = std::stoll(step);
      row.wall_seconds = std::stod(wall);
      row.train_psnr = std::stod(train);
      row.heldout_psnr = heldout.empty() ? -1 : std::stod(heldout);
      rows_.push_back(row);
    } catch (const std::exception&) {
      throw InputError(StrCat(path.string(), ": malformed row '", line, "'"));
    }
  }
}

void TrainingReport::Write() const {
  std::ostringstream csv;
  csv << "step,wall_seconds,train_psnr,heldout_psnr\n";
  for (const MetricsRow& row : rows_) {
    csv << row.step << "," << row.wall_seconds << "," << row.train_psnr << ",";
    if (row.heldout_psnr >= 0) csv << row.heldout_psnr;
    csv << "\n";
  }
  WriteStringAtomically((fs::path(dir_) / "metrics.csv").string(), csv.str());
  WritePsnrPlot((fs::path(dir_) / "psnr_vs_time.png").string(), rows_, "PSNR vs wall-clock time");
}

void WritePsnrPlot(const std::string& path, const std::vector<MetricsRow>& rows, const std::string& title) {
  const int width = 900, height = 540, left = 70, right = 30, top = 50, bottom = 60;
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double max_minutes = 1e-6, min_psnr = 1e9, max_psnr = -1e9;
  for (const MetricsRow& row : rows) {
    max_minutes = std::max(max_minutes, row.wall_seconds / 60.0);
    for (double p : {row.train_psnr, row.heldout_psnr}) {
      if (p >= 0 && std::isfinite(p)) {
        min_psnr = std::min(min_psnr, p);
        max_psnr = std::max(max_psnr, p);
      }
    }
  }
  if (min_psnr > max_psnr) min_psnr = 0, max_psnr = 1;
  min_psnr = std::floor(min_psnr / 5) * 5;
  max_psnr = std::ceil(max_psnr / 5) * 5 + (max_psnr == std::ceil(max_psnr / 5) * 5 ? 5 : 0);
  auto to_pixel = [&](double minutes, double psnr) {
    return cv::Point(left + static_cast<int>((width - left - right) * minutes / max_minutes),
                     height - bottom - static_cast<int>((height - top - bottom) * (psnr - min_psnr) / (max_psnr - min_psnr)));
  };
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  for (double p = min_psnr; p <= max_psnr + 1e-9; p += 5) {
    cv::line(canvas, to_pixel(0, p), to_pixel(max_minutes, p), grey, 1);
    cv::putText(canvas, std::to_string(static_cast<int>(p)), to_pixel(0, p) + cv::Point(-40, 5),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  }
  const double tick = max_minutes > 20 ? 5 : max_minutes > 5 ? 1 : max_minutes > 1 ? 0.5 : 0.1;
  for (double m = 0; m <= max_minutes + 1e-9; m += tick) {
    std::ostringstream label;
    label << m;
    cv::line(canvas, to_pixel(m, min_psnr), to_pixel(m, min_psnr) + cv::Point(0, 5), black, 1);
    cv::putText(canvas, label.str(), to_pixel(m, min_psnr) + cv::Point(-10, 22), cv::FONT_HERSHEY_SIMPLEX,
                0.5, black, 1, cv::LINE_AA);
  }
  cv::rectangle(canvas, to_pixel(0, max_psnr), to_pixel(max_minutes, min_psnr), black, 1);
  cv::putText(canvas, "wall-clock minutes since start", cv::Point(width / 2 - 130, height - 15),
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::putText(canvas, "PSNR (dB)", cv::Point(5, top - 15), cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::putText(canvas, title, cv::Point(left + 150, 30), cv::FONT_HERSHEY_SIMPLEX, 0.7, black, 1, cv::LINE_AA);
  const cv::Scalar train_colour(200, 120, 40), heldout_colour(30, 30, 220);
  std::vector<cv::Point> train, heldout;
  for (const MetricsRow& row : rows) {
    if (std::isfinite(row.train_psnr)) train.push_back(to_pixel(row.wall_seconds / 60, row.train_psnr));
    if (row.heldout_psnr >= 0) heldout.push_back(to_pixel(row.wall_seconds / 60, row.heldout_psnr));
  }
  if (train.size() > 1) cv::polylines(canvas, train, false, train_colour, 1, cv::LINE_AA);
  if (heldout.size() > 1) cv::polylines(canvas, heldout, false, heldout_colour, 2, cv::LINE_AA);
  for (const cv::Point& p : heldout) cv::circle(canvas, p, 3, heldout_colour, cv::FILLED);
  // Legend in the lower right, where PSNR curves (which rise) leave room.
  cv::putText(canvas, "train (batch)", cv::Point(width - 200, height - bottom - 40), cv::FONT_HERSHEY_SIMPLEX,
              0.5, train_colour, 1, cv::LINE_AA);
  cv::putText(canvas, "held-out views", cv::Point(width - 200, height - bottom - 18), cv::FONT_HERSHEY_SIMPLEX,
              0.5, heldout_colour, 2, cv::LINE_AA);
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
