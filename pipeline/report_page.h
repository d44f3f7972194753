// The page a person opens after a run: OUT/index.html (`nerf run`) or OUT/report/index.html
// (`nerf train`), self-contained (relative links only, no script from elsewhere, no server): the
// setup table, the PSNR/SSIM-against-time plot, the progression strip, the final held-out renders
// beside their photos with per-view PSNR, a top-down plot of the cameras and the scene box, the time
// per stage, peak memory and the video. A small script at the end of the page says whether every
// picture and the video loaded. Pictures are PNGs written with OpenCV.
#ifndef PIPELINE_REPORT_PAGE_H_
#define PIPELINE_REPORT_PAGE_H_

#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"

namespace nerf {

struct StageTime {
  std::string name;  // e.g. "poses: match"
  double seconds = 0;
};

struct HeldOutView {
  std::string name;
  std::string image;  // path relative to the page: render | photo
  double psnr = 0, ssim = 0;
};

struct ReportPage {
  std::string title;
  std::vector<SetupChoice> setup;          // what was chosen and why
  std::string scene_summary;               // kind, format, resolution, views
  std::string curve_plot;                  // relative paths of pictures (empty: left out)
  std::string curve_description;           // how the curve was measured
  std::string training_end;                // what ended training (its budget, or a flat curve)
  std::string curve_data;                  // relative path of its CSV
  std::vector<std::pair<std::string, std::string>> progression;  // (caption, picture)
  std::vector<HeldOutView> held_out;
  double held_out_psnr = -1, held_out_ssim = -1;
  std::string cameras_plot;
  std::vector<StageTime> stages;
  double peak_memory_gib = 0;
  std::string video;                       // relative path of the H.264 MP4 (empty: none)
  std::string disparity_video;
  // 3D results (relative paths; empty: none): the viewer page and the files it shows.
  std::string viewer, mesh, points, cameras;
};

// Writes the page atomically to `path`.
void WriteReportPage(const std::string& path, const ReportPage& page);

// Top-down view (along the scene's up axis) of the camera centres and viewing directions, the
// held-out cameras in another colour, and the sampling region (the unit cube of a contracted
// space, or the box / NDC frustum's footprint), as a PNG.
void WriteCameraPlot(const std::string& path, const PreparedScene& scene, const Eigen::Vector3f& box_min,
                     const Eigen::Vector3f& box_max);

}  // namespace nerf

#endif  // PIPELINE_REPORT_PAGE_H_
