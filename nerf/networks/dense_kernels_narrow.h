// fp32 kernels for dense layers with at most 4 outputs (the colour MLP's 64 -> 3 output layer).
// The register tiles of dense_kernels.cc hold 16 output rows per vector, so a 3-row layer wastes
// 13 of 16 lanes of every multiply-add. These put the inputs along the vector instead:
//
//   forward:         y(r, s) = sum_i A(r, i) x(i, s): 16 samples' dot products, their 16-lane
//                    partial sums added across lanes in one tree for the 16 samples at once;
//   weight gradient: grad_W(r, :) += sum_s d_y(r, s) x(:, s): whole input vectors scaled and summed
//                    per output row, every lane useful.
//
// Both take inputs in whole vectors only (in a multiple of 16, at most 64) and say whether they
// ran; other shapes stay on the general kernels. Internal to nerf_networks; AVX-512 builds.
#ifndef NERF_NETWORKS_DENSE_KERNELS_NARROW_H_
#define NERF_NETWORKS_DENSE_KERNELS_NARROW_H_

#include <cstddef>

#include "nerf/networks/dense_kernels.h"

namespace nerf {
namespace narrow {

// Whether a layer of `out` outputs and `in` inputs runs on these kernels: its forward (and any
// product with at most 4 rows), and its weight gradient, which takes up to 16 outputs in groups
// of 4 rows (for 16 outputs it reads fewer operands per multiply-add than a 16-row register tile).
bool Handles(int out, int in);
bool HandlesWeightGrad(int out, int in);

// DenseApply's definition (dense_kernels.h) for a shape Handles; false (nothing written) otherwise.
bool Apply(const float* A, const float* bias, int m, int k, const float* x, size_t n, DenseEpilogue epilogue,
           const float* post, float* y);

// grad_W += d_y x^T (out x in, column-major) for a shape HandlesWeightGrad; false (nothing added) otherwise.
// The bias gradient is the caller's.
bool AccumulateWeightGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W);

}  // namespace narrow
}  // namespace nerf

#endif  // NERF_NETWORKS_DENSE_KERNELS_NARROW_H_
