// fp32 kernels for the small dense layers of the fast field (widths <= 64, thousands of samples
// per call), where Eigen's general GEMM spends much of its time packing; these keep the outputs in
// registers and run the hidden layers well above Eigen's rate (docs/EVIDENCE.md,
// build/bench/dense_kernels_bench).
//
// Batches are column-major with one sample per column, as everywhere in nerf/: x is k x n, y is m x n,
// the weight A is m x k column-major. Each kernel keeps a tile of outputs for a few samples in
// AVX-512 registers and broadcasts one input at a time; builds without AVX-512 use plain loops.
// Products with at most 4 output rows (the colour MLP's output layer) and weight gradients with at
// most 16 rows, over 16-64 inputs, run on the kernels of dense_kernels_narrow.h instead, which put
// the inputs along the vectors (a 16-row tile would leave most of its lanes idle or reload).
// The scalar definitions these must match are DenseLayer's (nerf/networks/dense_layer.h).
//
// DensePrecision::kBf16 rounds both factors of every product to bfloat16 (fp32's exponent, 8 significant
// bits: relative error <= 2^-8) and sums the exact products in fp32. With AVX512-BF16 this is
// one instruction per 2 x 16 multiply-adds (vdpbf16ps), twice fp32's rate; elsewhere the same
// numbers come from rounding copies of the operands and the fp32 path (slower, same definition).
// The MLPs of the fast field train this way, as instant-ngp's run in fp16: a rounding of each
// operand, not of the sums, so each term of a sum is off by at most ~0.8 %.
#ifndef NERF_NETWORKS_DENSE_KERNELS_H_
#define NERF_NETWORKS_DENSE_KERNELS_H_

#include <cstddef>

namespace nerf {

enum class DensePrecision {
  kFp32,
  kBf16,  // factors rounded to bfloat16 (round to nearest even), products summed in fp32
};

// True where kBf16 runs on the bf16 dot-product instruction (built with AVX512-BF16).
bool DenseHasBf16Instructions();

// Where kBf16's products run: on AMX tiles (TDPBF16PS, nerf/networks/dense_kernels_amx.h) where the
// CPU and the kernel allow them, else on AVX512-BF16's vdpbf16ps, else emulated. The AMX kernels
// sum the same products in another order, so results agree to fp32 summation error.
enum class DenseBf16Backend { kAmx, kAvx512Bf16, kEmulated };
DenseBf16Backend ActiveDenseBf16Backend();
const char* DenseBf16BackendName(DenseBf16Backend backend);
// Process-wide, default true: whether kBf16 may use AMX where it can. Tests and benchmarks turn it
// off to run the AVX512-BF16 kernels on the same machine.
void AllowDenseAmx(bool allowed);

// x rounded to the nearest bfloat16 (ties to even), as a float. NaN stays NaN.
float RoundToBf16(float x);

enum class DenseEpilogue {
  kNone,      // y = A x (+ bias)
  kRelu,      // y = max(A x + bias, 0)
  kReluMask,  // y = (A x) * [post > 0]: the backward of a ReLU whose output was `post` (m x n)
};

// y(:, s) = epilogue(A x(:, s) + bias) for s < n. bias may be null (zero); post is used only by
// kReluMask. A: m x k, x: k x n, y and post: m x n, all column-major and contiguous.
void DenseApply(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                DenseEpilogue epilogue, const float* post, float* y,
                DensePrecision precision = DensePrecision::kFp32);

// One layer of a chain for DenseChainApply: weight (out x in, column-major) and bias (out; may be null).
struct DenseChainLayer {
  const float* weight;
  const float* bias;
  int in, out;
};
// y = the chain's output for x (layers[0].in x n) into y (layers.back().out x n): each layer
// DenseApply's, with a ReLU after every layer but the last. Forward only (the hidden activations
// are not kept): the same numbers as DenseApply layer by layer. With kBf16 on AMX and every width
// at most 64, 16 samples at a time run through all layers with their activations in the core's
// first-level cache, in bf16 (what the next layer rounds them to anyway).
void DenseChainApply(const DenseChainLayer* layers, int n_layers, const float* x, size_t n, float* y,
                     DensePrecision precision = DensePrecision::kFp32);

// The layer input gradient d_x = W^T d_y (W is out x in), times [post > 0] if post is not null
// (post: in x n, the ReLU output that was this layer's input).
void DenseInputGrad(const float* W, int out, int in, const float* d_y, size_t n, const float* post,
                    float* d_x, DensePrecision precision = DensePrecision::kFp32);

// grad_W += d_y x^T (out x in, column-major) and grad_b += rowsum(d_y) (out), over n samples. The
// bias gradient is an fp32 sum whatever the precision (it has no second factor to round).
void DenseAccumulateParamGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W,
                              float* grad_b, DensePrecision precision = DensePrecision::kFp32);

}  // namespace nerf

#endif  // NERF_NETWORKS_DENSE_KERNELS_H_
