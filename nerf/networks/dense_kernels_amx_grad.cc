// The weight gradient on AMX tiles: grad_W += d_y x^T, x^T and d_y rounded to bf16 in passes of
// kChunkSamples samples.
#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "nerf/networks/amx_tiles.h"
#include "nerf/networks/dense_kernels_amx.h"

#ifdef NERF_HAVE_AMX
#include "nerf/networks/bf16_packing.h"
#endif

namespace nerf {
namespace amx {

#ifdef NERF_HAVE_AMX

namespace {

using bf16::FirstLanes;

// ---- Weight gradient: G (in x out, = grad_W's column-major layout) += x^T d_y ----

// The 16 x 16 block of x^T at inputs i0.., samples s0.. (rows beyond n or columns beyond `in` read
// as zero), rounded to bf16 into xt (row stride `stride` elements).
void TransposeBlockToBf16(const float* x, int in, size_t n, size_t s0, int i0, uint16_t* xt, size_t stride) {
  const __mmask16 mask = FirstLanes(in - i0);
  __m512 r[16], t[16];
  for (int j = 0; j < 16; ++j) {
    r[j] = s0 + j < n ? _mm512_maskz_loadu_ps(mask, x + (s0 + j) * in + i0) : _mm512_setzero_ps();
  }
  // Within 128-bit lanes: pairs, then quadruples of rows; then the lanes themselves.
  for (int j = 0; j < 8; ++j) {
    t[2 * j] = _mm512_unpacklo_ps(r[2 * j], r[2 * j + 1]);
    t[2 * j + 1] = _mm512_unpackhi_ps(r[2 * j], r[2 * j + 1]);
  }
  for (int g = 0; g < 4; ++g) {
    const __m512d t0 = _mm512_castps_pd(t[4 * g]), t1 = _mm512_castps_pd(t[4 * g + 1]);
    const __m512d t2 = _mm512_castps_pd(t[4 * g + 2]), t3 = _mm512_castps_pd(t[4 * g + 3]);
    r[4 * g] = _mm512_castpd_ps(_mm512_unpacklo_pd(t0, t2));      // columns 0, 4, 8, 12 of rows 4g..4g+3
    r[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(t0, t2));  // columns 1, 5, 9, 13
    r[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(t1, t3));  // columns 2, 6, 10, 14
    r[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(t1, t3));  // columns 3, 7, 11, 15
  }
  for (int j = 0; j < 4; ++j) {
    const __m512 u = _mm512_shuffle_f32x4(r[j], r[4 + j], 0x44), v = _mm512_shuffle_f32x4(r[j], r[4 + j], 0xEE);
    const __m512 w = _mm512_shuffle_f32x4(r[8 + j], r[12 + j], 0x44);
    const __m512 z = _mm512_shuffle_f32x4(r[8 + j], r[12 + j], 0xEE);
    const __m512 column[4] = {_mm512_shuffle_f32x4(u, w, 0x88), _mm512_shuffle_f32x4(u, w, 0xDD),
                              _mm512_shuffle_f32x4(v, z, 0x88), _mm512_shuffle_f32x4(v, z, 0xDD)};
    for (int q = 0; q < 4; ++q) {
      const int i = i0 + j + 4 * q;
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(xt + i * stride + s0), (__m256i)_mm512_cvtneps_pbh(column[q]));
    }
  }
}

struct WeightGradOperands {
  const uint16_t* xt;  // in16 x samples32 bf16: x^T
  size_t samples32;
  const uint16_t* dyv;  // samples32 / 2 pairs x out16 x 2 bf16: d_y in pairs of samples
  int out16;
};

void AddGradTile(const float* c, int i0, int in, int o0, int out, float* grad_W) {
  const __mmask16 mask = FirstLanes(out - o0);
  for (int r = 0; r < 16 && i0 + r < in; ++r) {
    float* g = grad_W + static_cast<size_t>(i0 + r) * out + o0;
    _mm512_mask_storeu_ps(g, mask, _mm512_add_ps(_mm512_maskz_loadu_ps(mask, g), _mm512_load_ps(c + 16 * r)));
  }
}

template <bool kTwoInputs, bool kTwoOutputs>
void WeightGradBlock(const WeightGradOperands& op, int it, int ot, int in, int out, float* grad_W) {
  _tile_zero(0);
  if constexpr (kTwoOutputs) _tile_zero(1);
  if constexpr (kTwoInputs) _tile_zero(2);
  if constexpr (kTwoInputs && kTwoOutputs) _tile_zero(3);
  const int a_stride = static_cast<int>(2 * op.samples32), b_stride = 4 * op.out16;  // bytes
  for (size_t sc = 0; sc < op.samples32 / 32; ++sc) {
    const uint16_t* a = op.xt + 16 * it * op.samples32 + 32 * sc;
    _tile_loadd(4, a, a_stride);
    if constexpr (kTwoInputs) _tile_loadd(5, a + 16 * op.samples32, a_stride);
    const uint16_t* b = op.dyv + 2 * (16 * sc * op.out16 + 16 * ot);
    _tile_loadd(6, b, b_stride);
    if constexpr (kTwoOutputs) _tile_loadd(7, b + 32, b_stride);
    _tile_dpbf16ps(0, 4, 6);
    if constexpr (kTwoOutputs) _tile_dpbf16ps(1, 4, 7);
    if constexpr (kTwoInputs) _tile_dpbf16ps(2, 5, 6);
    if constexpr (kTwoInputs && kTwoOutputs) _tile_dpbf16ps(3, 5, 7);
  }
  alignas(64) float c[256];
  _tile_stored(0, c, 64);
  AddGradTile(c, 16 * it, in, 16 * ot, out, grad_W);
  if constexpr (kTwoOutputs) {
    _tile_stored(1, c, 64);
    AddGradTile(c, 16 * it, in, 16 * (ot + 1), out, grad_W);
  }
  if constexpr (kTwoInputs) {
    _tile_stored(2, c, 64);
    AddGradTile(c, 16 * (it + 1), in, 16 * ot, out, grad_W);
  }
  if constexpr (kTwoInputs && kTwoOutputs) {
    _tile_stored(3, c, 64);
    AddGradTile(c, 16 * (it + 1), in, 16 * (ot + 1), out, grad_W);
  }
}

}  // namespace

void DenseAccumulateWeightGradAmx(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W) {
  const int in16 = static_cast<int>(RoundUp(in, 16)), out16 = static_cast<int>(RoundUp(out, 16));
  thread_local std::vector<uint16_t> xt, dyv;
  xt.resize(in16 * kChunkSamples);
  dyv.resize(kChunkSamples * out16);
  ConfigureTiles();
  for (size_t first = 0; first < n; first += kChunkSamples) {
    const size_t count = std::min(kChunkSamples, n - first), samples32 = RoundUp(count, 32);
    const float* x_chunk = x + first * in;
    for (size_t s0 = 0; s0 < samples32; s0 += 16) {
      for (int i0 = 0; i0 < in16; i0 += 16) TransposeBlockToBf16(x_chunk, in, count, s0, i0, xt.data(), samples32);
    }
    for (size_t p = 0; p < samples32 / 2; ++p) {
      uint16_t* row = dyv.data() + 2 * p * out16;
      if (2 * p >= count) {
        std::fill_n(row, 2 * out16, 0);
        continue;
      }
      const float* a = d_y + (first + 2 * p) * out;
      bf16::InterleaveToBf16(a, 2 * p + 1 < count ? a + out : nullptr, out, out16, row);
    }
    const WeightGradOperands op{xt.data(), samples32, dyv.data(), out16};
    for (int it = 0; it < in16 / 16; it += 2) {
      for (int ot = 0; ot < out16 / 16; ot += 2) {
        DispatchPair(it + 1 < in16 / 16, ot + 1 < out16 / 16, [&](auto two_inputs, auto two_outputs) {
          WeightGradBlock<decltype(two_inputs)::value, decltype(two_outputs)::value>(op, it, ot, in, out, grad_W);
        });
      }
    }
  }
  _tile_release();
}

#else  // no AMX in this build

void DenseAccumulateWeightGradAmx(const float*, int, const float*, int, size_t, float*) {
  throw std::logic_error("DenseAccumulateWeightGradAmx: this build has no AMX (check AmxReady() first)");
}

#endif

}  // namespace amx
}  // namespace nerf
