// AVX-512 helpers that round fp32 operands to bfloat16 and lay them out for the bf16 kernels
// (dense_kernels.cc, dense_kernels_amx.cc, dense_kernels_amx_grad.cc). Internal to nerf_networks;
// AVX512-BF16 builds only.
//
// bf16 operands travel as uint16_t (their bit patterns); a pair of them as one uint32_t, the unit
// that vdpbf16ps and TDPBF16PS multiply and add: acc += a[2r] b[2r] + a[2r + 1] b[2r + 1].
#ifndef NERF_NETWORKS_BF16_PACKING_H_
#define NERF_NETWORKS_BF16_PACKING_H_

#ifdef __AVX512BF16__

#include <immintrin.h>

#include <algorithm>
#include <cstdint>

#include "nerf/networks/avx512_tiles.h"

namespace nerf {
namespace bf16 {

using tiles::FirstLanes;

// out[0, 2 pairs) = bf16(x[0, len)) followed by zeros (pairs = ceil(len / 2)).
inline void ConvertToBf16(const float* x, int len, int pairs, uint16_t* out) {
  for (int i = 0; i < 2 * pairs; i += 16) {
    const __mmask16 mask = FirstLanes(len - i);
    const __m256bh v = _mm512_cvtneps_pbh(_mm512_maskz_loadu_ps(mask, x + i));
    _mm256_mask_storeu_epi16(out + i, FirstLanes(2 * pairs - i), (__m256i)v);
  }
}

// out[2 i + e] = bf16((e ? b : a)[i]) for i < padded_len, zero where i >= len or b is null: the
// rows of two sample columns interleaved into pairs, for the weight gradient's sum over samples.
inline void InterleaveToBf16(const float* a, const float* b, int len, int padded_len, uint16_t* out) {
  alignas(64) static constexpr uint16_t kOrder[32] = {0, 16, 1, 17, 2,  18, 3,  19, 4,  20, 5,
                                                      21, 6, 22, 7, 23, 8, 24, 9, 25, 10, 26,
                                                      11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  const __m512i order = _mm512_load_si512(kOrder);
  for (int i = 0; i < padded_len; i += 16) {
    const __mmask16 mask = FirstLanes(len - i);
    const __m512 va = _mm512_maskz_loadu_ps(mask, a + i);
    const __m512 vb = b ? _mm512_maskz_loadu_ps(mask, b + i) : _mm512_setzero_ps();
    // Elements 0-15 from va, 16-31 from vb; then a0 b0 a1 b1 ...
    const __m512i both = _mm512_permutexvar_epi16(order, (__m512i)_mm512_cvtne2ps_pbh(vb, va));
    const int store = 2 * std::min(16, padded_len - i);
    _mm512_mask_storeu_epi16(out + 2 * i, store >= 32 ? ~__mmask32(0) : (__mmask32(1) << store) - 1, both);
  }
}

}  // namespace bf16
}  // namespace nerf

#endif  // __AVX512BF16__

#endif  // NERF_NETWORKS_BF16_PACKING_H_
