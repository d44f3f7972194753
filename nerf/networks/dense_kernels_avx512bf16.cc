#include "nerf/networks/dense_kernels_avx512bf16.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <vector>

#ifdef __AVX512BF16__
#include <immintrin.h>

#include "nerf/networks/avx512_tiles.h"
#include "nerf/networks/bf16_packing.h"
#endif

namespace nerf {
namespace avx512bf16 {

#ifdef __AVX512BF16__

namespace {

using bf16::ConvertToBf16;
using bf16::FirstLanes;
using bf16::InterleaveToBf16;
using tiles::AddParamGradTile;
using tiles::DispatchTiles;
using tiles::InitApplyTile;
using tiles::StoreApplyTile;
using tiles::TileWidth;

// DenseApply's tile in bf16: A_panel holds, per input pair p, Q vectors of 16 rows x 2 inputs; x
// holds each sample's inputs as `pairs` bf16 pairs.
template <int Q, int S>
inline void ApplyTileBf16(const uint16_t* A_panel, const float* bias_panel, int rows, int pairs,
                          const uint32_t* x, size_t s0, DenseEpilogue epilogue, const float* post, int m,
                          int row0, float* y) {
  __m512 acc[S][Q];
  InitApplyTile<Q, S>(bias_panel, acc);
  for (int p = 0; p < pairs; ++p) {
    __m512bh w[Q];
    for (int q = 0; q < Q; ++q) {
      w[q] = (__m512bh)_mm512_loadu_si512(A_panel + (static_cast<size_t>(p) * Q + q) * 32);
    }
    for (int j = 0; j < S; ++j) {
      const __m512bh v = (__m512bh)_mm512_set1_epi32(static_cast<int>(x[(s0 + j) * pairs + p]));
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_dpbf16_ps(acc[j][q], w[q], v);
    }
  }
  StoreApplyTile<Q, S>(acc, rows, s0, epilogue, post, m, row0, y);
}

template <int Q>
void ApplyPanelBf16(const uint16_t* A_panel, const float* bias_panel, int rows, int pairs, const uint32_t* x,
                    size_t n, DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  constexpr int S = TileWidth(Q);
  size_t s = 0;
  for (; s + S <= n; s += S) {
    ApplyTileBf16<Q, S>(A_panel, bias_panel, rows, pairs, x, s, epilogue, post, m, row0, y);
  }
  for (; s < n; ++s) ApplyTileBf16<Q, 1>(A_panel, bias_panel, rows, pairs, x, s, epilogue, post, m, row0, y);
}

void DenseApplyPanels(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                    DenseEpilogue epilogue, const float* post, float* y) {
  const int pairs = (k + 1) / 2;
  thread_local std::vector<uint16_t> x_bf16, packed;
  thread_local std::vector<float> packed_bias;
  x_bf16.resize(n * 2 * pairs);
  for (size_t s = 0; s < n; ++s) {
    ConvertToBf16(x + s * k, k, pairs, x_bf16.data() + s * 2 * pairs);
  }
  const uint32_t* x_pairs = reinterpret_cast<const uint32_t*>(x_bf16.data());
  for (int row0 = 0; row0 < m; row0 += 64) {
    const int rows = std::min(64, m - row0);
    const int width = 16 * ((rows + 15) / 16);
    // Per input pair p: rows of the panel interleaved with their two inputs 2p, 2p + 1.
    packed.resize(static_cast<size_t>(pairs) * 2 * width);
    for (int p = 0; p < pairs; ++p) {
      const float* a = A + static_cast<size_t>(2 * p) * m + row0;
      const bool has_second = 2 * p + 1 < k;
      InterleaveToBf16(a, has_second ? a + m : nullptr, rows, width,
                       packed.data() + static_cast<size_t>(p) * 2 * width);
    }
    if (bias) {
      packed_bias.assign(width, 0.0f);
      std::copy_n(bias + row0, rows, packed_bias.data());
    }
    DispatchTiles(rows, [&](auto q) {
      ApplyPanelBf16<decltype(q)::value>(packed.data(), bias ? packed_bias.data() : nullptr, rows, pairs,
                                         x_pairs, n, epilogue, post, m, row0, y);
    });
  }
}

// The weight gradient's tile in bf16: d_y_pairs holds, per sample pair t, the out16 rows of d_y
// interleaved with the two samples; x_pairs, per sample pair, the `in` inputs as pairs.
template <int Q, int C>
inline void ParamGradTileBf16(const uint16_t* d_y_pairs, int out16, int out, int rows, int row0,
                              const uint32_t* x_pairs, int in, int c0, size_t sample_pairs, float* grad_W) {
  __m512 acc[C][Q];
  for (int j = 0; j < C; ++j) {
    for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_setzero_ps();
  }
  for (size_t t = 0; t < sample_pairs; ++t) {
    __m512bh g[Q];
    for (int q = 0; q < Q; ++q) {
      g[q] = (__m512bh)_mm512_loadu_si512(d_y_pairs + (t * out16 + row0 + 16 * q) * 2);
    }
    for (int j = 0; j < C; ++j) {
      const __m512bh v = (__m512bh)_mm512_set1_epi32(static_cast<int>(x_pairs[t * in + c0 + j]));
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_dpbf16_ps(acc[j][q], g[q], v);
    }
  }
  AddParamGradTile<Q, C>(acc, out, rows, row0, c0, grad_W);
}

void AccumulateWeightGradPanels(const float* d_y, int out, const float* x, int in, size_t n,
                                  float* grad_W) {
  const size_t sample_pairs = (n + 1) / 2;
  const int out16 = 16 * ((out + 15) / 16);
  thread_local std::vector<uint16_t> d_y_bf16, x_bf16;
  d_y_bf16.resize(sample_pairs * out16 * 2);
  x_bf16.resize(sample_pairs * in * 2);
  for (size_t t = 0; t < sample_pairs; ++t) {
    const bool has_second = 2 * t + 1 < n;
    InterleaveToBf16(d_y + 2 * t * out, has_second ? d_y + (2 * t + 1) * out : nullptr, out, out16,
                     d_y_bf16.data() + t * out16 * 2);
  }
  for (size_t t = 0; t < sample_pairs; ++t) {
    const bool has_second = 2 * t + 1 < n;
    InterleaveToBf16(x + 2 * t * in, has_second ? x + (2 * t + 1) * in : nullptr, in, in,
                     x_bf16.data() + t * in * 2);
  }
  const uint32_t* x_pairs = reinterpret_cast<const uint32_t*>(x_bf16.data());
  for (int row0 = 0; row0 < out; row0 += 64) {
    const int rows = std::min(64, out - row0);
    DispatchTiles(rows, [&](auto q) {
      constexpr int Q = decltype(q)::value;
      constexpr int C = TileWidth(Q);
      int c = 0;
      for (; c + C <= in; c += C) {
        ParamGradTileBf16<Q, C>(d_y_bf16.data(), out16, out, rows, row0, x_pairs, in, c, sample_pairs, grad_W);
      }
      for (; c < in; ++c) {
        ParamGradTileBf16<Q, 1>(d_y_bf16.data(), out16, out, rows, row0, x_pairs, in, c, sample_pairs, grad_W);
      }
    });
  }
}

}  // namespace

void DenseApply(const float* A, const float* bias, int m, int k, const float* x, size_t n, DenseEpilogue epilogue,
                const float* post, float* y) {
  DenseApplyPanels(A, bias, m, k, x, n, epilogue, post, y);
}

void AccumulateWeightGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W) {
  AccumulateWeightGradPanels(d_y, out, x, in, n, grad_W);
}

#else  // no AVX512-BF16 in this build

void DenseApply(const float*, const float*, int, int, const float*, size_t, DenseEpilogue, const float*, float*) {
  throw std::logic_error("avx512bf16::DenseApply: this build has no AVX512-BF16 (DenseHasBf16Instructions)");
}

void AccumulateWeightGrad(const float*, int, const float*, int, size_t, float*) {
  throw std::logic_error("avx512bf16::AccumulateWeightGrad: this build has no AVX512-BF16 (DenseHasBf16Instructions)");
}

#endif

}  // namespace avx512bf16
}  // namespace nerf
