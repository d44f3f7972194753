#include "nerf/networks/dense_kernels.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "nerf/networks/avx512_tiles.h"
#include "nerf/networks/dense_kernels_amx.h"
#include "nerf/networks/dense_kernels_avx512bf16.h"
#include "nerf/networks/dense_kernels_narrow.h"

namespace nerf {
namespace {

using MatrixMap = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>>;
using ConstMatrixMap = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>>;

#ifdef __AVX512F__

using tiles::DispatchTiles;
using tiles::FirstLanes;
using tiles::InitApplyTile;
using tiles::LastTileMask;
using tiles::StoreApplyTile;
using tiles::AddParamGradTile;
using tiles::TileWidth;

// One panel of at most 64 rows: A_panel is k x (16 Q) column-major, zero-padded; rows = the
// panel's real row count (the last tile is stored under a mask). K: k known at compile time (0:
// only at run time). The tile reads its S samples' inputs at a stride of k floats; with 16 samples
// (Q = 1) and a run-time stride GCC 12 keeps one pointer per sample and spills them, reloading one
// before every multiply-add, where a compile-time stride makes them offsets from one pointer.
template <int Q, int S, int K = 0>
inline void ApplyTile(const float* A_panel, const float* bias_panel, int rows, int k, const float* x,
                      size_t s0, DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  const int stride = K > 0 ? K : k;
  const float* group = x + s0 * stride;
  __m512 acc[S][Q];
  InitApplyTile<Q, S>(bias_panel, acc);
  for (int i = 0; i < stride; ++i) {
    __m512 w[Q];
    for (int q = 0; q < Q; ++q) w[q] = _mm512_loadu_ps(A_panel + static_cast<size_t>(i) * 16 * Q + 16 * q);
    for (int j = 0; j < S; ++j) {
      const __m512 v = _mm512_set1_ps(group[j * stride + i]);
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_fmadd_ps(w[q], v, acc[j][q]);
    }
  }
  StoreApplyTile<Q, S>(acc, rows, s0, epilogue, post, m, row0, y);
}

template <int Q, int K>
void ApplyPanelWithStride(const float* A_panel, const float* bias_panel, int rows, int k, const float* x, size_t n,
                          DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  constexpr int S = TileWidth(Q);
  size_t s = 0;
  for (; s + S <= n; s += S) ApplyTile<Q, S, K>(A_panel, bias_panel, rows, k, x, s, epilogue, post, m, row0, y);
  for (; s < n; ++s) ApplyTile<Q, 1, K>(A_panel, bias_panel, rows, k, x, s, epilogue, post, m, row0, y);
}

template <int Q>
void ApplyPanel(const float* A_panel, const float* bias_panel, int rows, int k, const float* x, size_t n,
                DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  // The fast field's 16-row layers have 64 inputs (density MLP output).
  if (Q == 1 && k == 64) {
    ApplyPanelWithStride<Q, 64>(A_panel, bias_panel, rows, k, x, n, epilogue, post, m, row0, y);
  } else {
    ApplyPanelWithStride<Q, 0>(A_panel, bias_panel, rows, k, x, n, epilogue, post, m, row0, y);
  }
}

// grad_W's columns c0.. c0 + C of one panel of rows, over n samples: d_y_panel holds each sample's
// 16 Q rows (zero-padded past the panel's real rows) at a stride of d_y_stride floats. The loads are
// unmasked: once the loop holds a masked load, GCC 12 keeps the accumulators in memory and stores
// every one of them at each sample, which ran at a third of the rate (docs/EVIDENCE.md).
template <int Q, int C>
inline void ParamGradTile(const float* d_y_panel, size_t d_y_stride, int out, int rows, int row0, const float* x,
                          int in, int c0, size_t n, float* grad_W) {
  __m512 acc[C][Q];
  for (int j = 0; j < C; ++j) {
    for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_setzero_ps();
  }
  for (size_t s = 0; s < n; ++s) {
    __m512 g[Q];
    for (int q = 0; q < Q; ++q) g[q] = _mm512_loadu_ps(d_y_panel + s * d_y_stride + 16 * q);
    for (int j = 0; j < C; ++j) {
      const __m512 v = _mm512_set1_ps(x[s * in + c0 + j]);
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_fmadd_ps(g[q], v, acc[j][q]);
    }
  }
  AddParamGradTile<Q, C>(acc, out, rows, row0, c0, grad_W);
}

// The last `rest` (< C) columns of a panel in one tile of that width: one more pass over the samples
// instead of one per column.
template <int Q, int R>
inline void ParamGradLastColumns(int rest, const float* d_y_panel, size_t d_y_stride, int out, int rows, int row0,
                                 const float* x, int in, int c0, size_t n, float* grad_W) {
  if constexpr (R > 0) {
    if (rest == R) {
      ParamGradTile<Q, R>(d_y_panel, d_y_stride, out, rows, row0, x, in, c0, n, grad_W);
    } else {
      ParamGradLastColumns<Q, R - 1>(rest, d_y_panel, d_y_stride, out, rows, row0, x, in, c0, n, grad_W);
    }
  }
}

// One panel of at most 64 rows (row0..): d_y's rows read in place where they fill the panel's 16 Q
// lanes, else copied zero-padded.
template <int Q>
void ParamGradPanel(const float* d_y, int out, int rows, int row0, const float* x, int in, size_t n,
                    float* grad_W) {
  const float* d_y_panel = d_y + row0;
  size_t d_y_stride = out;
  if (rows != 16 * Q) {
    thread_local std::vector<float> padded;
    padded.assign(n * 16 * Q, 0.0f);
    for (size_t s = 0; s < n; ++s) std::copy_n(d_y + s * out + row0, rows, padded.data() + s * 16 * Q);
    d_y_panel = padded.data();
    d_y_stride = 16 * Q;
  }
  constexpr int C = TileWidth(Q);
  int c = 0;
  for (; c + C <= in; c += C) ParamGradTile<Q, C>(d_y_panel, d_y_stride, out, rows, row0, x, in, c, n, grad_W);
  ParamGradLastColumns<Q, C - 1>(in - c, d_y_panel, d_y_stride, out, rows, row0, x, in, c, n, grad_W);
}

// Samples per pass of the weight gradient. Every column tile streams all of the pass's d_y and x;
// a pass of 256 samples (at most 128 KiB of both) stays in L2 for all the tiles, where whole
// batches came from L3 once per tile (docs/EVIDENCE.md).
constexpr size_t kParamGradSamples = 256;

#endif  // __AVX512F__

// A copy of count floats rounded to bf16, in a per-thread buffer (slot 0 or 1).
const float* RoundedCopy(const float* x, size_t count, int slot) {
  thread_local std::vector<float> copies[2];
  copies[slot].resize(count);
  for (size_t i = 0; i < count; ++i) copies[slot][i] = RoundToBf16(x[i]);
  return copies[slot].data();
}

void DenseApplyFp32(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                    DenseEpilogue epilogue, const float* post, float* y);

}  // namespace

namespace {

std::atomic<bool> amx_allowed{true};

// AMX for batches of at least two tiles of samples: smaller ones are not worth configuring the tiles.
bool UseAmx(size_t n) { return n >= 32 && amx_allowed.load(std::memory_order_relaxed) && amx::AmxReady(); }

// Products over fewer inputs are padded to a tile's 32: the 64->3 layer's input gradient (3
// inputs) ran faster on AVX512-BF16 (docs/EVIDENCE.md).
constexpr int kAmxMinInputs = 16;

}  // namespace

DenseBf16Backend ActiveDenseBf16Backend() {
  if (amx_allowed.load() && amx::AmxReady()) return DenseBf16Backend::kAmx;
  return DenseHasBf16Instructions() ? DenseBf16Backend::kAvx512Bf16 : DenseBf16Backend::kEmulated;
}

const char* DenseBf16BackendName(DenseBf16Backend backend) {
  switch (backend) {
    case DenseBf16Backend::kAmx:
      return "AMX";
    case DenseBf16Backend::kAvx512Bf16:
      return "AVX512-BF16";
    case DenseBf16Backend::kEmulated:
      return "emulated";
  }
  return "?";
}

void AllowDenseAmx(bool allowed) { amx_allowed.store(allowed); }

bool DenseHasBf16Instructions() {
#ifdef __AVX512BF16__
  return true;
#else
  return false;
#endif
}

float RoundToBf16(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  if ((bits & 0x7FFFFFFFu) > 0x7F800000u) return x;  // NaN
  bits += 0x7FFFu + ((bits >> 16) & 1u);               // round to nearest, ties to even
  bits &= 0xFFFF0000u;
  std::memcpy(&x, &bits, sizeof(bits));
  return x;
}

void DenseApply(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                DenseEpilogue epilogue, const float* post, float* y, DensePrecision precision) {
  if (precision == DensePrecision::kBf16) {
    if (UseAmx(n) && k >= kAmxMinInputs) {
      amx::DenseApplyAmx(A, bias, m, k, x, n, epilogue, post, y);
      return;
    }
#ifdef __AVX512BF16__
    avx512bf16::DenseApply(A, bias, m, k, x, n, epilogue, post, y);
#else
    DenseApplyFp32(RoundedCopy(A, static_cast<size_t>(m) * k, 0), bias, m, k,
                   RoundedCopy(x, static_cast<size_t>(k) * n, 1), n, epilogue, post, y);
#endif
    return;
  }
  DenseApplyFp32(A, bias, m, k, x, n, epilogue, post, y);
}

namespace {

void DenseApplyFp32(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                    DenseEpilogue epilogue, const float* post, float* y) {
#ifdef __AVX512F__
  if (narrow::Apply(A, bias, m, k, x, n, epilogue, post, y)) return;
  // Panels of 64 rows, each packed k x (16 Q) with zero padding (a few KiB, reused per thread).
  thread_local std::vector<float> packed, packed_bias;
  for (int row0 = 0; row0 < m; row0 += 64) {
    const int rows = std::min(64, m - row0);
    const int width = 16 * ((rows + 15) / 16);
    packed.assign(static_cast<size_t>(k) * width, 0.0f);
    for (int i = 0; i < k; ++i) {
      std::copy_n(A + static_cast<size_t>(i) * m + row0, rows,
                  packed.data() + static_cast<size_t>(i) * width);
    }
    if (bias) {
      packed_bias.assign(width, 0.0f);
      std::copy_n(bias + row0, rows, packed_bias.data());
    }
    DispatchTiles(rows, [&](auto q) {
      ApplyPanel<decltype(q)::value>(packed.data(), bias ? packed_bias.data() : nullptr, rows, k, x, n,
                                     epilogue, post, m, row0, y);
    });
  }
#else
  MatrixMap out(y, m, n);
  out.noalias() = ConstMatrixMap(A, m, k) * ConstMatrixMap(x, k, n);
  if (bias) out.colwise() += Eigen::Map<const Eigen::VectorXf>(bias, m);
  if (epilogue == DenseEpilogue::kRelu) out = out.cwiseMax(0.0f);
  if (epilogue == DenseEpilogue::kReluMask) {
    out = (ConstMatrixMap(post, m, n).array() > 0.0f).select(out, 0.0f);
  }
#endif
}

}  // namespace

void DenseChainApply(const DenseChainLayer* layers, int n_layers, const float* x, size_t n, float* y,
                     DensePrecision precision) {
  if (n_layers < 1) throw std::invalid_argument("DenseChainApply: no layers");
  bool fused = precision == DensePrecision::kBf16 && UseAmx(n) && layers[0].in <= 256;
  for (int l = 0; l < n_layers; ++l) {
    if (l + 1 < n_layers && layers[l + 1].in != layers[l].out) {
      throw std::invalid_argument("DenseChainApply: a layer's inputs are not the previous layer's outputs");
    }
    fused = fused && layers[l].out <= 64 && layers[l].in >= kAmxMinInputs;
  }
  if (fused) {
    amx::DenseChainApplyAmx(layers, n_layers, x, n, y);
    return;
  }
  thread_local std::vector<float> hidden[2];
  const float* in = x;
  for (int l = 0; l < n_layers; ++l) {
    const DenseChainLayer& layer = layers[l];
    const bool last = l + 1 == n_layers;
    float* out = y;
    if (!last) {
      hidden[l % 2].resize(static_cast<size_t>(layer.out) * n);
      out = hidden[l % 2].data();
    }
    DenseApply(layer.weight, layer.bias, layer.out, layer.in, in, n, last ? DenseEpilogue::kNone : DenseEpilogue::kRelu,
               nullptr, out, precision);
    in = out;
  }
}

void DenseInputGrad(const float* W, int out, int in, const float* d_y, size_t n, const float* post,
                    float* d_x, DensePrecision precision) {
  thread_local std::vector<float> transposed;
  transposed.resize(static_cast<size_t>(in) * out);
  MatrixMap(transposed.data(), in, out) = ConstMatrixMap(W, out, in).transpose();
  DenseApply(transposed.data(), nullptr, in, out, d_y, n,
             post ? DenseEpilogue::kReluMask : DenseEpilogue::kNone, post, d_x, precision);
}

namespace {

// sums += d_y's row sums (d_y: rows x n, column-major), in one pass over the samples.
void AccumulateRowSums(const float* d_y, int rows, size_t n, float* sums) {
#ifdef __AVX512F__
  for (int row0 = 0; row0 < rows; row0 += 64) {
    const int panel = std::min(64, rows - row0), tiles = (panel + 15) / 16;
    __mmask16 mask[4];
    __m512 acc[4];
    for (int q = 0; q < 4; ++q) {
      mask[q] = FirstLanes(panel - 16 * q);
      acc[q] = _mm512_setzero_ps();
    }
    for (size_t s = 0; s < n; ++s) {
      const float* column = d_y + s * rows + row0;
      for (int q = 0; q < tiles; ++q) acc[q] = _mm512_add_ps(acc[q], _mm512_maskz_loadu_ps(mask[q], column + 16 * q));
    }
    for (int q = 0; q < tiles; ++q) {
      float* out = sums + row0 + 16 * q;
      _mm512_mask_storeu_ps(out, mask[q], _mm512_add_ps(_mm512_maskz_loadu_ps(mask[q], out), acc[q]));
    }
  }
#else
  Eigen::Map<Eigen::VectorXf>(sums, rows) += ConstMatrixMap(d_y, rows, n).rowwise().sum();
#endif
}

}  // namespace

void DenseAccumulateParamGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W,
                              float* grad_b, DensePrecision precision) {
  AccumulateRowSums(d_y, out, n, grad_b);
  if (precision == DensePrecision::kBf16) {
    if (UseAmx(n)) {
      amx::DenseAccumulateWeightGradAmx(d_y, out, x, in, n, grad_W);
      return;
    }
#ifdef __AVX512BF16__
    avx512bf16::AccumulateWeightGrad(d_y, out, x, in, n, grad_W);
    return;
#else
    d_y = RoundedCopy(d_y, static_cast<size_t>(out) * n, 0);
    x = RoundedCopy(x, static_cast<size_t>(in) * n, 1);
#endif
  }
#ifdef __AVX512F__
  if (narrow::AccumulateWeightGrad(d_y, out, x, in, n, grad_W)) return;
  for (size_t s0 = 0; s0 < n; s0 += kParamGradSamples) {
    const size_t count = std::min(kParamGradSamples, n - s0);
    const float* d_y_pass = d_y + s0 * out;
    const float* x_pass = x + s0 * in;
    for (int row0 = 0; row0 < out; row0 += 64) {
      const int rows = std::min(64, out - row0);
      DispatchTiles(rows, [&](auto q) {
        ParamGradPanel<decltype(q)::value>(d_y_pass, out, rows, row0, x_pass, in, count, grad_W);
      });
    }
  }
#else
  MatrixMap(grad_W, out, in).noalias() += ConstMatrixMap(d_y, out, n) * ConstMatrixMap(x, in, n).transpose();
#endif
}

}  // namespace nerf
