#include "pipeline/heldout_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "nerf/core/random.h"
#include "nerf/models/seed/render_image.h"
#include "pipeline/image_metrics.h"
#include "pipeline/session.h"

namespace nerf {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// The camera whose pixel (i, j) is pixel (k i, k j) of `camera`: the same rays through the same
// pixel centres.
PinholeCamera StridedCamera(const PinholeCamera& camera, int k) {
  PinholeCamera strided = camera;
  strided.width = (camera.width + k - 1) / k;
  strided.height = (camera.height + k - 1) / k;
  strided.fx = camera.fx / k;
  strided.fy = camera.fy / k;
  strided.cx = camera.cx / k + 0.5 - 0.5 / k;
  strided.cy = camera.cy / k + 0.5 - 0.5 / k;
  return strided;
}

// The camera of the window [x0, x0 + width) x [y0, y0 + height) of `camera`.
PinholeCamera WindowCamera(const PinholeCamera& camera, int x0, int y0, int width, int height) {
  PinholeCamera window = camera;
  window.width = width;
  window.height = height;
  window.cx = camera.cx - x0;
  window.cy = camera.cy - y0;
  return window;
}

Image Crop(const Image& image, int x0, int y0, int width, int height) {
  Image out(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = image.at(x0 + x, y0 + y, c);
    }
  }
  return out;
}

// 1st, 2nd, 3rd, 4th, ..., 11th, 12th, 13th, ..., 21st.
std::string Ordinal(int n) {
  const int tens = n % 100, units = n % 10;
  const char* suffix = (tens >= 11 && tens <= 13) ? "th" : units == 1 ? "st" : units == 2 ? "nd" : units == 3 ? "rd" : "th";
  return std::to_string(n) + suffix;
}

double MeanOf(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? 0.0 : sum / values.size();
}

}  // namespace

HeldOutMetrics EvaluateFull(const TrainableModel& model, const PreparedScene& scene, const std::vector<int>& views,
                            std::vector<Image>* rendered, const std::vector<Eigen::Matrix4d>* poses) {
  const auto start = std::chrono::steady_clock::now();
  HeldOutMetrics metrics;
  model.PrepareForRendering();  // counted in the render time of the views it serves
  metrics.render_seconds += Seconds(start);
  double mse_sum = 0;
  for (size_t k = 0; k < views.size(); ++k) {
    // A view of a barely trained (foggy) field can take many seconds to render.
    if (StopRequested()) throw EvaluationStopped();
    const PreparedView& view = scene.views[views[k]];
    const auto render_start = std::chrono::steady_clock::now();
    RenderedImage image = model.Render(view.camera, poses ? (*poses)[k] : view.world_from_cam);
    metrics.render_seconds += Seconds(render_start);
    const double mse = MeanSquaredError(image.rgb, view.rgb);
    mse_sum += mse;
    metrics.view_psnr.push_back(Psnr(mse));
    metrics.view_ssim.push_back(Ssim(image.rgb, view.rgb));
    if (rendered) rendered->push_back(std::move(image.rgb));
  }
  metrics.psnr = MeanOf(metrics.view_psnr);
  metrics.ssim = MeanOf(metrics.view_ssim);
  metrics.psnr_of_mean_mse = views.empty() ? 0.0 : Psnr(mse_sum / views.size());
  metrics.seconds = Seconds(start);
  return metrics;
}

HeldOutEstimator::HeldOutEstimator(const PreparedScene& scene, const std::vector<int>& views, uint64_t seed)
    : scene_(scene), views_(views) {
  double pixels = 0;
  for (int v : views_) pixels += static_cast<double>(scene.views[v].camera.width) * scene.views[v].camera.height;
  stride_ = std::max(1, static_cast<int>(std::lround(std::sqrt(pixels / kPsnrPixels))));
  const double tile_fraction = std::min(1.0, kSsimPixels / std::max(1.0, pixels));
  for (int v : views_) {
    const PinholeCamera& camera = scene.views[v].camera;
    // The cells of a kTile grid, then a seeded random subset of them, each cell as likely.
    std::vector<Tile> cells;
    for (int y = 0; y < camera.height; y += kTile) {
      for (int x = 0; x < camera.width; x += kTile) {
        cells.push_back({x, y, std::min(kTile, camera.width - x), std::min(kTile, camera.height - y)});
      }
    }
    const size_t n = std::clamp<size_t>(std::lround(cells.size() * tile_fraction), 1, cells.size());
    RandomStream rng(seed, static_cast<uint64_t>(v));
    for (size_t k = 0; k < n; ++k) std::swap(cells[k], cells[k + rng.Below(cells.size() - k)]);
    cells.resize(n);
    tiles_.push_back(cells);
  }
}

HeldOutMetrics HeldOutEstimator::Evaluate(const TrainableModel& model) const {
  const auto start = std::chrono::steady_clock::now();
  HeldOutMetrics metrics;
  double mse_sum = 0;
  for (size_t k = 0; k < views_.size(); ++k) {
    const PreparedView& view = scene_.views[views_[k]];
    // PSNR over the strided pixels.
    const PinholeCamera strided = StridedCamera(view.camera, stride_);
    const Image sparse = model.Render(strided, view.world_from_cam).rgb;
    double se = 0;
    size_t n = 0;
    for (int y = 0; y < strided.height; ++y) {
      for (int x = 0; x < strided.width; ++x) {
        for (int c = 0; c < 3; ++c) {
          const double d = sparse.at(x, y, c) - view.rgb.at(stride_ * x, stride_ * y, c);
          se += d * d;
          ++n;
        }
      }
    }
    mse_sum += se / n;
    metrics.view_psnr.push_back(Psnr(se / n));
    // SSIM over the cells: each rendered with SSIM's window margin where the image has pixels
    // there (at the image's border the window reflects, as in the full image), pixel-weighted.
    // A window (34 x 34 pixels) is less than one of the renderer's tiles, so one Render call would
    // keep a single thread busy: the windows are shared out to the threads instead, each rendering
    // its windows alone (a nested parallel region runs on its one thread). A pixel's colour does not
    // depend on which rays share its batch, so the figures are those of the windows in turn.
    const std::vector<Tile>& cells = tiles_[k];
    std::vector<double> cell_ssim(cells.size());
#pragma omp parallel for schedule(dynamic)
    for (size_t t = 0; t < cells.size(); ++t) {
      const Tile& cell = cells[t];
      const int x0 = std::max(0, cell.x0 - kMargin), y0 = std::max(0, cell.y0 - kMargin);
      const int x1 = std::min(view.camera.width, cell.x0 + cell.width + kMargin);
      const int y1 = std::min(view.camera.height, cell.y0 + cell.height + kMargin);
      const Image window = model.Render(WindowCamera(view.camera, x0, y0, x1 - x0, y1 - y0), view.world_from_cam).rgb;
      cell_ssim[t] = SsimOver(window, Crop(view.rgb, x0, y0, x1 - x0, y1 - y0), cell.x0 - x0, cell.y0 - y0, cell.width,
                              cell.height);
    }
    double ssim_sum = 0, ssim_pixels = 0;
    for (size_t t = 0; t < cells.size(); ++t) {
      ssim_sum += cell_ssim[t] * cells[t].width * cells[t].height;
      ssim_pixels += cells[t].width * cells[t].height;
    }
    metrics.view_ssim.push_back(ssim_pixels > 0 ? ssim_sum / ssim_pixels : 0.0);
  }
  metrics.psnr = MeanOf(metrics.view_psnr);
  metrics.ssim = MeanOf(metrics.view_ssim);
  metrics.psnr_of_mean_mse = views_.empty() ? 0.0 : Psnr(mse_sum / views_.size());
  metrics.seconds = Seconds(start);
  return metrics;
}

std::string HeldOutEstimator::Description() const {
  size_t tiles = 0;
  for (const auto& view_tiles : tiles_) tiles += view_tiles.size();
  std::ostringstream out;
  out << "estimate on all " << views_.size() << " held-out views: PSNR from every " << Ordinal(stride_)
      << " pixel of every " << Ordinal(stride_) << " row, SSIM from " << tiles << " random cells of a " << kTile << "x" << kTile << "-pixel grid";
  return out.str();
}

}  // namespace nerf
