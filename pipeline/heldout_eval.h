// Held-out evaluation: the quantity `nerf eval` reports, and the cheaper estimate of it that the
// training curve takes every minute or so.
//
// Full: every held-out view rendered whole; per view PSNR (of its mean squared error) and SSIM
// (pipeline/image_metrics.h); the figures are the means over the views. This is `nerf eval`.
// Estimate, on the same views: PSNR from every k-th pixel of every k-th row, k chosen so that all
// views together give about 60,000 pixels (a fixed subset spread evenly over each image: its mean
// squared error is an unbiased estimate of the full one), SSIM from a fixed random set of the cells
// of a 24 x 24 grid over each view (every pixel as likely to be counted; about 60,000 pixels in all),
// each rendered with a 5-pixel margin inside the image so that SSIM's 11 x 11 window sees exactly the
// pixels it sees in the full image (and the same reflection at the image's border). Both are rendered
// through pixel centres exactly as the full image is. The cost stays near half a frame whatever the
// view count.
#ifndef PIPELINE_HELDOUT_EVAL_H_
#define PIPELINE_HELDOUT_EVAL_H_

#include <stdexcept>
#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"
#include "nerf/models/model.h"

namespace nerf {

// Thrown by EvaluateFull between views once StopRequested() (SIGINT / SIGTERM) is set.
struct EvaluationStopped : std::runtime_error {
  EvaluationStopped() : std::runtime_error("stopped during the held-out evaluation") {}
};

struct HeldOutMetrics {
  double psnr = 0;  // mean over views of each view's PSNR
  double ssim = 0;  // mean over views
  double psnr_of_mean_mse = 0;
  std::vector<double> view_psnr, view_ssim;
  double seconds = 0;         // spent rendering and scoring
  double render_seconds = 0;  // of which rendering
};

// Full images of `views` (what `nerf eval` prints). `rendered` (if not null) receives the images.
// poses (if not null): one world_from_cam per entry of `views` to render it from, instead of the
// scene's (nerf eval --refine-test-poses).
HeldOutMetrics EvaluateFull(const TrainableModel& model, const PreparedScene& scene, const std::vector<int>& views,
                            std::vector<Image>* rendered = nullptr,
                            const std::vector<Eigen::Matrix4d>* poses = nullptr);

class HeldOutEstimator {
 public:
  HeldOutEstimator(const PreparedScene& scene, const std::vector<int>& views, uint64_t seed = 0);
  HeldOutMetrics Evaluate(const TrainableModel& model) const;
  // How the estimate is measured, for reports.
  std::string Description() const;

  int stride() const { return stride_; }

  static constexpr double kPsnrPixels = 60000;  // over all views
  static constexpr double kSsimPixels = 60000;
  static constexpr int kTile = 24;              // SSIM: tile interiors, kTile x kTile pixels
  static constexpr int kMargin = 5;             // SSIM's window radius

 private:
  struct Tile {
    int x0, y0, width, height;  // a grid cell (partial at the right and bottom edges)
  };
  const PreparedScene& scene_;
  std::vector<int> views_;
  std::vector<std::vector<Tile>> tiles_;  // per view
  int stride_ = 1;
};

}  // namespace nerf

#endif  // PIPELINE_HELDOUT_EVAL_H_
