#include "nerf/networks/dense_kernels_narrow.h"

#include <algorithm>

#ifdef __AVX512F__
#include <immintrin.h>

#include "nerf/networks/avx512_tiles.h"
#endif

namespace nerf {
namespace narrow {

#ifdef __AVX512F__

bool Handles(int out, int in) { return out >= 1 && out <= 4 && in >= 16 && in <= 64 && in % 16 == 0; }
bool HandlesWeightGrad(int out, int in) { return out >= 1 && out <= 16 && in >= 16 && in <= 64 && in % 16 == 0; }

namespace {

using tiles::DispatchOneToFour;

// _mm512_shuffle_f32x4 and _mm512_permutexvar_ps with every lane written: the unmasked intrinsics
// pass GCC 12 an undefined source that it warns about (maybe-uninitialized).
template <int kImm>
inline __m512 ShuffleBlocks(__m512 a, __m512 b) {
  return _mm512_maskz_shuffle_f32x4(static_cast<__mmask16>(0xFFFF), a, b, kImm);
}
inline __m512 Permute(__m512i index, __m512 v) {
  return _mm512_maskz_permutexvar_ps(static_cast<__mmask16>(0xFFFF), index, v);
}

// Lane j of the result: the sum of the 16 lanes of v[j]. Each level adds the two halves of the
// partial sums of twice as many samples (256-bit halves, then 128-bit blocks, then pairs and single
// lanes within blocks), which leaves sample 4 l + q in lane 4 q + l; the last permute undoes that.
inline __m512 SumLanesOfSixteen(const __m512 (&v)[16]) {
  __m512 halves[8], blocks[4], pairs[2];
  for (int p = 0; p < 8; ++p) {
    const __m512 a = v[2 * p], b = v[2 * p + 1];
    halves[p] =
        _mm512_add_ps(ShuffleBlocks<_MM_SHUFFLE(1, 0, 1, 0)>(a, b), ShuffleBlocks<_MM_SHUFFLE(3, 2, 3, 2)>(a, b));
  }
  for (int p = 0; p < 4; ++p) {
    const __m512 a = halves[2 * p], b = halves[2 * p + 1];
    blocks[p] =
        _mm512_add_ps(ShuffleBlocks<_MM_SHUFFLE(2, 0, 2, 0)>(a, b), ShuffleBlocks<_MM_SHUFFLE(3, 1, 3, 1)>(a, b));
  }
  for (int p = 0; p < 2; ++p) {
    const __m512 a = blocks[2 * p], b = blocks[2 * p + 1];
    pairs[p] = _mm512_add_ps(_mm512_shuffle_ps(a, b, _MM_SHUFFLE(1, 0, 1, 0)),
                             _mm512_shuffle_ps(a, b, _MM_SHUFFLE(3, 2, 3, 2)));
  }
  const __m512 lanes = _mm512_add_ps(_mm512_shuffle_ps(pairs[0], pairs[1], _MM_SHUFFLE(2, 0, 2, 0)),
                                     _mm512_shuffle_ps(pairs[0], pairs[1], _MM_SHUFFLE(3, 1, 3, 1)));
  const __m512i sample_order = _mm512_setr_epi32(0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15);
  return Permute(sample_order, lanes);
}

// y for k = 16 KV inputs: A_rows holds A's m rows contiguously (m x k, row-major). Groups of 16
// samples; a partial last group is read from a zero-padded copy.
template <int KV>
void ApplyRows(const float* A_rows, const float* bias, int m, const float* x, size_t n, DenseEpilogue epilogue,
               const float* post, float* y) {
  constexpr int k = 16 * KV;
  alignas(64) float padded[16 * k];
  alignas(64) float sums[4][16];
  for (size_t s0 = 0; s0 < n; s0 += 16) {
    const size_t count = std::min<size_t>(16, n - s0);
    const float* group = x + s0 * k;
    if (count < 16) {
      std::fill(std::copy_n(group, count * k, padded), padded + 16 * k, 0.0f);
      group = padded;
    }
    for (int r = 0; r < m; ++r) {
      __m512 w[KV], acc[16];
      for (int v = 0; v < KV; ++v) w[v] = _mm512_loadu_ps(A_rows + r * k + 16 * v);
      for (int j = 0; j < 16; ++j) {
        acc[j] = _mm512_mul_ps(_mm512_loadu_ps(group + j * k), w[0]);
        for (int v = 1; v < KV; ++v) acc[j] = _mm512_fmadd_ps(_mm512_loadu_ps(group + j * k + 16 * v), w[v], acc[j]);
      }
      _mm512_store_ps(sums[r], SumLanesOfSixteen(acc));
    }
    for (size_t j = 0; j < count; ++j) {
      for (int r = 0; r < m; ++r) {
        const size_t at = (s0 + j) * m + r;
        float value = sums[r][j] + (bias ? bias[r] : 0.0f);
        if (epilogue == DenseEpilogue::kRelu) value = std::max(value, 0.0f);
        if (epilogue == DenseEpilogue::kReluMask && !(post[at] > 0.0f)) value = 0.0f;
        y[at] = value;
      }
    }
  }
}

// grad_W += d_y x^T for the OUT output rows row0.. of `out` and 16 KV inputs: one accumulator per
// output row and input vector, and two sets of them (even and odd samples) where one set is too
// few to hide the multiply-adds' latency.
template <int OUT, int KV>
void AccumulateRows(const float* d_y, int out, int row0, const float* x, size_t n, float* grad_W) {
  constexpr int in = 16 * KV, kSets = OUT * KV <= 8 ? 2 : 1;
  __m512 acc[kSets][OUT][KV];
  for (int t = 0; t < kSets; ++t) {
    for (int r = 0; r < OUT; ++r) {
      for (int v = 0; v < KV; ++v) acc[t][r][v] = _mm512_setzero_ps();
    }
  }
  const float* d_y_rows = d_y + row0;
  size_t s = 0;
  for (; s + kSets <= n; s += kSets) {
    for (int t = 0; t < kSets; ++t) {
      for (int r = 0; r < OUT; ++r) {
        const __m512 g = _mm512_set1_ps(d_y_rows[(s + t) * out + r]);
        for (int v = 0; v < KV; ++v) {
          acc[t][r][v] = _mm512_fmadd_ps(_mm512_loadu_ps(x + (s + t) * in + 16 * v), g, acc[t][r][v]);
        }
      }
    }
  }
  for (; s < n; ++s) {
    for (int r = 0; r < OUT; ++r) {
      const __m512 g = _mm512_set1_ps(d_y_rows[s * out + r]);
      for (int v = 0; v < KV; ++v) {
        acc[0][r][v] = _mm512_fmadd_ps(_mm512_loadu_ps(x + s * in + 16 * v), g, acc[0][r][v]);
      }
    }
  }
  alignas(64) float lanes[16];
  for (int r = 0; r < OUT; ++r) {
    for (int v = 0; v < KV; ++v) {
      __m512 total = acc[0][r][v];
      for (int t = 1; t < kSets; ++t) total = _mm512_add_ps(total, acc[t][r][v]);
      _mm512_store_ps(lanes, total);
      for (int l = 0; l < 16; ++l) grad_W[(16 * v + l) * out + row0 + r] += lanes[l];
    }
  }
}

}  // namespace

bool Apply(const float* A, const float* bias, int m, int k, const float* x, size_t n, DenseEpilogue epilogue,
           const float* post, float* y) {
  if (!Handles(m, k)) return false;
  // A is column-major; its rows, contiguous, are what the dot products read.
  alignas(64) float A_rows[4 * 64];
  for (int r = 0; r < m; ++r) {
    for (int i = 0; i < k; ++i) A_rows[r * k + i] = A[static_cast<size_t>(i) * m + r];
  }
  DispatchOneToFour(k / 16, [&](auto kv) { ApplyRows<decltype(kv)::value>(A_rows, bias, m, x, n, epilogue, post, y); });
  return true;
}

bool AccumulateWeightGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W) {
  if (!HandlesWeightGrad(out, in)) return false;
  // Groups of 4 rows: 16 accumulators for 64 inputs, each reading 4 input vectors per 4 broadcasts.
  // In passes of samples whose inputs stay in L2 for all the groups.
  constexpr size_t kPassSamples = 512;
  for (size_t s0 = 0; s0 < n; s0 += kPassSamples) {
    const size_t count = std::min(kPassSamples, n - s0);
    for (int row0 = 0; row0 < out; row0 += 4) {
      DispatchOneToFour(std::min(4, out - row0), [&](auto rows) {
        DispatchOneToFour(in / 16, [&](auto kv) {
          AccumulateRows<decltype(rows)::value, decltype(kv)::value>(d_y + s0 * out, out, row0, x + s0 * in, count,
                                                                     grad_W);
        });
      });
    }
  }
  return true;
}

#else  // no AVX-512: the general kernels' plain loops serve every shape

bool Handles(int, int) { return false; }
bool HandlesWeightGrad(int, int) { return false; }

bool Apply(const float*, const float*, int, int, const float*, size_t, DenseEpilogue, const float*, float*) {
  return false;
}
bool AccumulateWeightGrad(const float*, int, const float*, int, size_t, float*) { return false; }

#endif  // __AVX512F__

}  // namespace narrow
}  // namespace nerf
