// The bf16 dense-layer products on AVX512-BF16 (vdpbf16ps: 16 lanes of two bf16 products summed
// in fp32), in register tiles. They compute DensePrecision::kBf16 (nerf/networks/dense_kernels.h)
// where AMX is not available (nerf/networks/dense_kernels_amx.h).
//
// Internal to nerf_networks: dense_kernels.cc calls these in builds with AVX512-BF16.
#ifndef NERF_NETWORKS_DENSE_KERNELS_AVX512BF16_H_
#define NERF_NETWORKS_DENSE_KERNELS_AVX512BF16_H_

#include <cstddef>

#include "nerf/networks/dense_kernels.h"

namespace nerf {
namespace avx512bf16 {

// DenseApply with DensePrecision::kBf16.
void DenseApply(const float* A, const float* bias, int m, int k, const float* x, size_t n, DenseEpilogue epilogue,
                const float* post, float* y);

// grad_W += d_y x^T with bf16 factors (the weights only; the caller adds the bias gradient).
void AccumulateWeightGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W);

}  // namespace avx512bf16
}  // namespace nerf

#endif  // NERF_NETWORKS_DENSE_KERNELS_AVX512BF16_H_
