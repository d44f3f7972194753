#include "pipeline/report_page.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {

std::string Escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Fixed(double value, int digits) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << value;
  return out.str();
}

std::string Duration(double seconds) {
  if (seconds < 90) return Fixed(seconds, 1) + " s";
  return Fixed(seconds / 60.0, 1) + " min";
}

constexpr const char* kStyle = R"(
body { font-family: sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; } td, th { padding: 0.25em 0.8em; border-bottom: 1px solid #eee; text-align: left; vertical-align: top; }
img, video { max-width: 100%; } figure { display: inline-block; margin: 0.4em; vertical-align: top; }
figcaption { font-size: 0.9em; color: #555; } .note { color: #555; font-size: 0.9em; }
)";

// Runs after the page has loaded: says whether every picture and the video could be shown.
constexpr const char* kCheckScript = R"(
<script>
window.addEventListener('load', function () {
  var broken = [];
  document.querySelectorAll('img').forEach(function (img) {
    if (!img.complete || img.naturalWidth === 0) broken.push(img.getAttribute('src'));
  });
  var videos = document.querySelectorAll('video');
  var pending = videos.length;
  function done() {
    var status = document.getElementById('load-status');
    status.setAttribute('data-broken', broken.length);
    status.textContent = broken.length === 0
        ? 'Every picture' + (videos.length ? ' and video' : '') + ' on this page loaded.'
        : 'Could not load: ' + broken.join(', ');
  }
  if (pending === 0) { done(); return; }
  videos.forEach(function (video) {
    var settle = function (ok) {
      if (!ok) broken.push(video.querySelector('source').getAttribute('src'));
      if (--pending === 0) done();
    };
    if (video.readyState >= 1) { settle(true); return; }
    video.addEventListener('loadedmetadata', function () { settle(true); }, { once: true });
    video.querySelector('source').addEventListener('error', function () { settle(false); }, { once: true });
  });
});
</script>
)";

}  // namespace

void WriteReportPage(const std::string& path, const ReportPage& page) {
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << Escape(page.title)
       << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n<h1>" << Escape(page.title) << "</h1>\n";
  if (!page.scene_summary.empty()) html << "<p>" << Escape(page.scene_summary) << "</p>\n";
  if (page.held_out_psnr >= 0) {
    html << "<p><b>Held-out PSNR " << Fixed(page.held_out_psnr, 2) << " dB, SSIM " << Fixed(page.held_out_ssim, 4)
         << "</b> over " << page.held_out.size() << " views (full images, as <code>nerf eval</code>).</p>\n";
  }
  if (!page.video.empty()) {
    html << "<h2>Video</h2>\n<video controls loop muted autoplay width=\"800\"><source src=\"" << Escape(page.video)
         << "\" type=\"video/mp4\"></video>\n";
    if (!page.disparity_video.empty()) {
      html << "<p class=\"note\">Disparity: <a href=\"" << Escape(page.disparity_video) << "\">"
           << Escape(page.disparity_video) << "</a></p>\n";
    }
  }
  if (!page.viewer.empty()) {
    html << "<h2>3D results</h2>\n<p><a href=\"" << Escape(page.viewer) << "\">3D viewer</a> (mesh, points and the "
         << "training cameras; opens without a network). Files, in the input's world frame: <a href=\""
         << Escape(page.mesh) << "\">mesh</a>, <a href=\"" << Escape(page.points) << "\">point cloud</a>, <a href=\""
         << Escape(page.cameras) << "\">cameras (transforms.json)</a>.</p>\n";
  }
  html << "<h2>Scene setup</h2>\n<table>\n<tr><th>choice</th><th>value</th><th>why</th></tr>\n";
  for (const SetupChoice& choice : page.setup) {
    html << "<tr><td>" << Escape(choice.name) << "</td><td>" << Escape(choice.value) << "</td><td>"
         << Escape(choice.reason) << "</td></tr>\n";
  }
  html << "</table>\n";
  if (!page.curve_plot.empty()) {
    html << "<h2>Error against run time</h2>\n<img src=\"" << Escape(page.curve_plot) << "\" alt=\"PSNR and SSIM against time\">\n"
         << "<p class=\"note\">" << Escape(page.curve_description) << " Data: <a href=\"" << Escape(page.curve_data)
         << "\">metrics.csv</a>.</p>\n";
    if (!page.training_end.empty()) html << "<p>Training ended: " << Escape(page.training_end) << ".</p>\n";
  }
  if (!page.progression.empty()) {
    html << "<h2>Progression (render | photo)</h2>\n";
    for (const auto& [caption, picture] : page.progression) {
      html << "<figure><img src=\"" << Escape(picture) << "\" alt=\"" << Escape(caption) << "\" width=\"560\"><figcaption>"
           << Escape(caption) << "</figcaption></figure>\n";
    }
  }
  if (!page.held_out.empty()) {
    html << "<h2>Held-out views (render | photo)</h2>\n";
    for (const HeldOutView& view : page.held_out) {
      html << "<figure><img src=\"" << Escape(view.image) << "\" alt=\"" << Escape(view.name) << "\" width=\"560\"><figcaption>"
           << Escape(view.name) << ": PSNR " << Fixed(view.psnr, 2) << " dB, SSIM " << Fixed(view.ssim, 4)
           << "</figcaption></figure>\n";
    }
  }
  if (!page.cameras_plot.empty()) {
    html << "<h2>Cameras from above</h2>\n<img src=\"" << Escape(page.cameras_plot) << "\" alt=\"camera centres from above\">\n";
  }
  html << "<h2>Time and memory</h2>\n<table>\n";
  double total = 0;
  for (const StageTime& stage : page.stages) {
    html << "<tr><td>" << Escape(stage.name) << "</td><td>" << Duration(stage.seconds) << "</td></tr>\n";
    total += stage.seconds;
  }
  if (!page.stages.empty()) html << "<tr><th>all stages</th><th>" << Duration(total) << "</th></tr>\n";
  if (page.peak_memory_gib > 0) {
    html << "<tr><td>peak memory</td><td>" << Fixed(page.peak_memory_gib, 2) << " GiB</td></tr>\n";
  }
  html << "</table>\n<p id=\"load-status\" class=\"note\">Checking that every picture loaded...</p>\n" << kCheckScript
       << "</body>\n</html>\n";
  WriteStringAtomically(path, html.str());
}

void WriteCameraPlot(const std::string& path, const PreparedScene& scene, const Eigen::Vector3f& box_min,
                     const Eigen::Vector3f& box_max) {
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  const Eigen::Vector3d up = CameraUpDirection(poses);
  const Eigen::Vector3d e1 = up.unitOrthogonal(), e2 = up.cross(e1);
  std::vector<Eigen::Vector2d> points;
  for (const Eigen::Matrix4d& pose : poses) {
    const Eigen::Vector3d c = pose.block<3, 1>(0, 3);
    points.emplace_back(c.dot(e1), c.dot(e2));
  }
  std::vector<Eigen::Vector2d> box;
  const bool has_box = (box_max - box_min).minCoeff() > 0;
  if (has_box) {
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d p((corner & 1 ? box_max : box_min).x(), (corner & 2 ? box_max : box_min).y(),
                              (corner & 4 ? box_max : box_min).z());
      box.emplace_back(p.dot(e1), p.dot(e2));
    }
  }
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto* set : {&points, &box}) {
    for (const Eigen::Vector2d& p : *set) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  const double span = std::max(1e-9, (hi - lo).maxCoeff());
  const int size = 640, margin = 40;
  const double scale = (size - 2 * margin) / span;
  auto to_pixel = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(margin + (p.x() - lo.x()) * scale),
                     static_cast<int>(size - margin - (p.y() - lo.y()) * scale));
  };
  cv::Mat canvas(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
  if (has_box) {
    // The box's outline from above: the hull of its projected corners.
    std::vector<cv::Point> corners, hull;
    for (const Eigen::Vector2d& p : box) corners.push_back(to_pixel(p));
    cv::convexHull(corners, hull);
    cv::polylines(canvas, hull, true, cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
  }
  const double arrow = 0.06 * span;
  for (size_t i = 0; i < poses.size(); ++i) {
    const bool test = scene.views[i].split == Split::kTest;
    const cv::Scalar colour = test ? cv::Scalar(40, 40, 220) : cv::Scalar(200, 120, 40);
    const Eigen::Vector3d forward = -poses[i].block<3, 1>(0, 2);
    const Eigen::Vector2d direction(forward.dot(e1), forward.dot(e2));
    const Eigen::Vector2d tip = points[i] + arrow * direction.normalized();
    cv::arrowedLine(canvas, to_pixel(points[i]), to_pixel(tip), colour, 1, cv::LINE_AA, 0, 0.3);
    cv::circle(canvas, to_pixel(points[i]), 3, colour, cv::FILLED, cv::LINE_AA);
  }
  cv::putText(canvas, "training cameras", cv::Point(10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(200, 120, 40), 1,
              cv::LINE_AA);
  cv::putText(canvas, "held-out cameras", cv::Point(10, 40), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(40, 40, 220), 1,
              cv::LINE_AA);
  if (has_box) {
    cv::putText(canvas, "sampling region", cv::Point(10, 60), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(120, 120, 120), 1,
                cv::LINE_AA);
  }
  WriteFileAtomically(path, [&](const std::string& temp) {
    if (!cv::imwrite(temp, canvas)) throw InputError(StrCat(path, ": cannot write plot"));
  });
}

}  // namespace nerf
