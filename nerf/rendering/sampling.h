// Where along a ray NeRF samples: stratified depths for the coarse pass, and inverse-transform
// sampling of the coarse weights (nerf-pytorch's sample_pdf) for the fine pass.
//
// Depths carry no gradient in NeRF (nerf-pytorch detaches the fine samples), so these work on double
// values; callers convert to their scalar type.
#ifndef NERF_RENDERING_SAMPLING_H_
#define NERF_RENDERING_SAMPLING_H_

#include <vector>

#include "nerf/core/random.h"

namespace nerf {

// n depths in [near, far]: linear in depth, or in disparity (lindisp). With perturb, each depth is
// drawn uniformly in its stratum (between the midpoints around it), as nerf-pytorch does.
void StratifiedDepths(double near, double far, int n, bool lindisp, bool perturb,
                      RandomStream* rng, double* z);

// Draws n_samples from the piecewise-constant pdf on `bins` (n_bins + 1 edges) given by `weights`
// (n_bins values, 1e-5 added to each). det: evenly spaced u in [0, 1]; otherwise uniform random u.
void SamplePdf(const double* bins, const double* weights, int n_bins, int n_samples, bool det,
               RandomStream* rng, double* samples);

}  // namespace nerf

#endif  // NERF_RENDERING_SAMPLING_H_
