#include "nerf/rendering/sampling.h"

#include <algorithm>
#include <cmath>

namespace nerf {

void StratifiedDepths(double near, double far, int n, bool lindisp, bool perturb,
                      RandomStream* rng, double* z) {
  for (int k = 0; k < n; ++k) {
    const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 0.0;
    z[k] = lindisp ? 1.0 / (1.0 / near * (1.0 - t) + 1.0 / far * t) : near * (1.0 - t) + far * t;
  }
  if (!perturb) return;
  // Midpoints bound the strata; the first and last strata are half-open at near and far.
  std::vector<double> original(z, z + n);
  for (int k = 0; k < n; ++k) {
    const double lower = k == 0 ? original[0] : 0.5 * (original[k - 1] + original[k]);
    const double upper = k == n - 1 ? original[n - 1] : 0.5 * (original[k] + original[k + 1]);
    z[k] = lower + (upper - lower) * rng->Uniform();
  }
}

void SamplePdf(const double* bins, const double* weights, int n_bins, int n_samples, bool det,
               RandomStream* rng, double* samples) {
  // Weights that are not finite, or negative, count as 0: the samples stay finite and inside the
  // bins (such weights mean a diverged step, which training detects and stops at).
  auto weight = [&](int b) { return std::isfinite(weights[b]) && weights[b] > 0 ? weights[b] : 0.0; };
  std::vector<double> cdf(n_bins + 1, 0.0);
  double total = 0.0;
  for (int b = 0; b < n_bins; ++b) total += weight(b) + 1e-5;
  for (int b = 0; b < n_bins; ++b) cdf[b + 1] = cdf[b] + (weight(b) + 1e-5) / total;
  for (int s = 0; s < n_samples; ++s) {
    const double u = det ? (n_samples > 1 ? static_cast<double>(s) / (n_samples - 1) : 0.0)
                         : rng->Uniform();
    // searchsorted(cdf, u, right=True): the first edge strictly above u.
    const int index = static_cast<int>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
    const int below = std::max(0, index - 1);
    const int above = std::min(n_bins, index);
    double denom = cdf[above] - cdf[below];
    if (denom < 1e-5) denom = 1.0;
    const double t = (u - cdf[below]) / denom;
    samples[s] = bins[below] + t * (bins[above] - bins[below]);
  }
}

}  // namespace nerf
