// AVX-512 register-tile helpers shared by the dense-layer kernels (dense_kernels.cc,
// dense_kernels_avx512bf16.cc, dense_kernels_narrow.cc): each kernel keeps a tile of outputs for a
// few samples in zmm registers, Q 16-row vectors per sample. Internal to nerf_networks; AVX-512 builds.
#ifndef NERF_NETWORKS_AVX512_TILES_H_
#define NERF_NETWORKS_AVX512_TILES_H_

#ifdef __AVX512F__

#include <immintrin.h>

#include <cstddef>
#include <type_traits>
#include <utility>

#include "nerf/networks/dense_kernels.h"

namespace nerf {
namespace tiles {

// Samples (or weight-gradient columns) per register tile for Q 16-row tiles: as many as keep
// S * Q accumulators and Q weight vectors within the 32 zmm registers.
constexpr int TileWidth(int q) { return q == 1 ? 16 : q == 2 ? 10 : q == 3 ? 7 : 5; }

// Mask of the first `count` of 16 lanes (count clamped to [0, 16]).
inline __mmask16 FirstLanes(int count) {
  return count <= 0 ? 0 : count >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << count) - 1);
}

// Mask of the real rows in the last of Q 16-row tiles that hold `rows` rows.
template <int Q>
inline __mmask16 LastTileMask(int rows) {
  return FirstLanes(rows - 16 * (Q - 1));
}

// Starts each of DenseApply's S x Q accumulators at the panel's bias (or zero).
template <int Q, int S>
inline void InitApplyTile(const float* bias_panel, __m512 (&acc)[S][Q]) {
  for (int j = 0; j < S; ++j) {
    for (int q = 0; q < Q; ++q)
      acc[j][q] = bias_panel ? _mm512_loadu_ps(bias_panel + 16 * q) : _mm512_setzero_ps();
  }
}

// Writes the S x Q accumulator tile of DenseApply (samples s0.., rows row0..) through the epilogue.
template <int Q, int S>
inline void StoreApplyTile(const __m512 (&acc)[S][Q], int rows, size_t s0, DenseEpilogue epilogue,
                           const float* post, int m, int row0, float* y) {
  const __mmask16 last = LastTileMask<Q>(rows);
  for (int j = 0; j < S; ++j) {
    float* out = y + (s0 + j) * m + row0;
    for (int q = 0; q < Q; ++q) {
      const __mmask16 mask = q + 1 < Q ? static_cast<__mmask16>(0xFFFF) : last;
      __m512 v = acc[j][q];
      if (epilogue == DenseEpilogue::kRelu) {
        // Under a full mask: GCC 12 warns (maybe-uninitialized) on _mm512_max_ps's undefined source.
        v = _mm512_maskz_max_ps(static_cast<__mmask16>(0xFFFF), v, _mm512_setzero_ps());
      } else if (epilogue == DenseEpilogue::kReluMask) {
        const __m512 p = _mm512_maskz_loadu_ps(mask, post + (s0 + j) * m + row0 + 16 * q);
        v = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(p, _mm512_setzero_ps(), _CMP_GT_OQ), v);
      }
      _mm512_mask_storeu_ps(out + 16 * q, mask, v);
    }
  }
}

// Adds the C x Q accumulator tile of a weight gradient (columns c0.., rows row0..) to grad_W.
template <int Q, int C>
inline void AddParamGradTile(const __m512 (&acc)[C][Q], int out, int rows, int row0, int c0, float* grad_W) {
  const __mmask16 last = LastTileMask<Q>(rows);
  for (int j = 0; j < C; ++j) {
    float* column = grad_W + static_cast<size_t>(c0 + j) * out + row0;
    for (int q = 0; q < Q; ++q) {
      const __mmask16 mask = q + 1 < Q ? static_cast<__mmask16>(0xFFFF) : last;
      const __m512 old = _mm512_maskz_loadu_ps(mask, column + 16 * q);
      _mm512_mask_storeu_ps(column + 16 * q, mask, _mm512_add_ps(old, acc[j][q]));
    }
  }
}


// Runs f(std::integral_constant<int, v>()) for v = value in 1..4 (above 4: 4).
template <typename F>
void DispatchOneToFour(int value, F&& f) {
  switch (value) {
    case 1:
      f(std::integral_constant<int, 1>());
      break;
    case 2:
      f(std::integral_constant<int, 2>());
      break;
    case 3:
      f(std::integral_constant<int, 3>());
      break;
    default:
      f(std::integral_constant<int, 4>());
      break;
  }
}

// Runs f(std::integral_constant<int, Q>()) for Q = ceil(rows / 16) in 1..4.
template <typename F>
void DispatchTiles(int rows, F&& f) {
  DispatchOneToFour((rows + 15) / 16, std::forward<F>(f));
}

}  // namespace tiles
}  // namespace nerf

#endif  // __AVX512F__

#endif  // NERF_NETWORKS_AVX512_TILES_H_
