// The bf16 dense-layer products on Intel AMX tiles (TDPBF16PS: a 16 x 16 fp32 tile += a 16 x 32
// bf16 tile times a 32 x 16 bf16 tile, in pairs of products summed in fp32). They compute what
// DensePrecision::kBf16 defines (nerf/networks/dense_kernels.h): factors rounded to bfloat16,
// exact products summed in fp32, only in another order than the AVX512-BF16 kernels.
//
// Internal to nerf_networks: dense_kernels.cc calls these when AmxReady().
#ifndef NERF_NETWORKS_DENSE_KERNELS_AMX_H_
#define NERF_NETWORKS_DENSE_KERNELS_AMX_H_

#include <cstddef>

#include "nerf/networks/dense_kernels.h"

namespace nerf {
namespace amx {

// True where this build has AMX-BF16 and the kernel lets this process use the tile data
// (Linux asks each process to request it: arch_prctl(ARCH_REQ_XCOMP_PERM)). Asked once.
bool AmxReady();

// DenseApply with DensePrecision::kBf16, for n >= 1. Call only when AmxReady().
void DenseApplyAmx(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                   DenseEpilogue epilogue, const float* post, float* y);

// DenseChainApply with DensePrecision::kBf16, for n >= 1 and every layer's out <= 64. Call only when
// AmxReady(). The same tile products, in the same order, as DenseApplyAmx layer by layer.
void DenseChainApplyAmx(const DenseChainLayer* layers, int n_layers, const float* x, size_t n, float* y);
// grad_W += d_y x^T with bf16 factors (the weights only; the caller adds the bias gradient).
void DenseAccumulateWeightGradAmx(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W);

}  // namespace amx
}  // namespace nerf

#endif  // NERF_NETWORKS_DENSE_KERNELS_AMX_H_
