// The 8 feature pairs (2 floats, 8 bytes each) of 8 hash-table entries in one AVX-512 register, from
// eight 64-bit loads put together: what the hash encoding reads per corner (hash_grid.cc), shared
// with bench/hash_grid_bench so that its probe times exactly that sequence. On CPUs with the
// gather-data-sampling fix (Intel up to Ice Lake) the 8-lane gather instruction takes about 25
// cycles, these about 8 (docs/EVIDENCE.md).
#ifndef NERF_ENCODINGS_TABLE_PAIR_LOADS_H_
#define NERF_ENCODINGS_TABLE_PAIR_LOADS_H_

#ifdef __AVX512F__
#include <immintrin.h>

#include <cstdint>

namespace nerf {

// 64-bit lane j of the result: the 2 floats at table + at[j].
inline __m512 LoadTablePairs(const float* table, const uint32_t* at) {
  auto pair = [table, at](int j) { return reinterpret_cast<const double*>(table + at[j]); };
  const __m128d p01 = _mm_loadh_pd(_mm_load_sd(pair(0)), pair(1)), p23 = _mm_loadh_pd(_mm_load_sd(pair(2)), pair(3));
  const __m128d p45 = _mm_loadh_pd(_mm_load_sd(pair(4)), pair(5)), p67 = _mm_loadh_pd(_mm_load_sd(pair(6)), pair(7));
  const __m256d p03 = _mm256_set_m128d(p23, p01), p47 = _mm256_set_m128d(p67, p45);
  // Broadcasts under masks rather than an insert: GCC 12 warns (maybe-uninitialized) on the
  // undefined upper half that _mm512_castpd256_pd512 leaves.
  return _mm512_castpd_ps(_mm512_mask_broadcast_f64x4(_mm512_maskz_broadcast_f64x4(0x0F, p03), 0xF0, p47));
}

}  // namespace nerf

#endif  // __AVX512F__

#endif  // NERF_ENCODINGS_TABLE_PAIR_LOADS_H_
