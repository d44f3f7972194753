#include "nerf/encodings/hash_grid.h"

#include <algorithm>
#include <cstring>
#include <random>

#ifdef __SSE2__
#include <immintrin.h>
#endif

#include "nerf/encodings/table_pair_loads.h"
#include "util/error.h"

namespace nerf {

void HashGridConfig::Check() const {
  CheckOptionValues(*this);
  if (!(finest_resolution >= base_resolution)) {
    throw InputError("hash grid finest_resolution must be >= base_resolution");
  }
}

HashGrid::HashGrid(const HashGridConfig& config) : config_(config) {
  config.Check();
  const double growth =
      config.levels > 1
          ? std::exp((std::log(config.finest_resolution) - std::log(config.base_resolution)) /
                     (config.levels - 1))
          : 1.0;
  const size_t table = size_t{1} << config.log2_table_size;
  level_offsets_.push_back(0);
  for (int l = 0; l < config.levels; ++l) {
    const double scale = config.base_resolution * std::pow(growth, l);
    const uint32_t vertices = static_cast<uint32_t>(std::ceil(scale)) + 1;
    const double dense_entries = static_cast<double>(vertices) * vertices * vertices;
    const bool dense = dense_entries <= static_cast<double>(table);
    const size_t entries = dense ? static_cast<size_t>(dense_entries) : table;
    scales_.push_back(scale);
    vertices_per_axis_.push_back(vertices);
    dense_.push_back(dense);
    level_sizes_.push_back(entries);
    level_offsets_.push_back(level_offsets_.back() + entries * config.features);
  }
}

void HashGrid::Initialize(uint64_t seed, float* params) const {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> dist(-1e-4f, 1e-4f);
  for (size_t k = 0; k < n_params(); ++k) params[k] = dist(rng);
}

namespace {

// Prefetches the table entries of samples [*done, to) of a block's 8 corners, in the order they are
// then read, and moves *done to there. Into the second-level cache (locality 2): a block's entries
// are read one block later, and a block touches more lines than the first-level cache holds.
template <int kForWrite>
inline void PrefetchCorners(const float* table, const uint32_t* index, size_t to, size_t* done) {
  for (size_t s = *done; s < to; ++s) {
    for (int c = 0; c < 8; ++c) __builtin_prefetch(table + index[c * HashGrid::kBlock + s], kForWrite, 2);
  }
  *done = std::max(*done, to);
}

#ifdef __AVX512F__
// Lanes 2 j and 2 j + 1 of the result are lane j of w: sample j's weight for both its features.
inline __m512 WeightPerPair(const float* w) {
  const __m512i pair_lanes = _mm512_set_epi32(7, 7, 6, 6, 5, 5, 4, 4, 3, 3, 2, 2, 1, 1, 0, 0);
  return _mm512_permutexvar_ps(pair_lanes, _mm512_castps256_ps512(_mm256_load_ps(w)));
}

// The 8 samples' feature pairs (64-bit lane j: sample j) to out[(s + j) * out_stride + {0, 1}].
inline void StorePairs(__m512 sum, float* out, size_t s, int out_stride) {
  alignas(64) double pairs[8];
  _mm512_store_pd(pairs, _mm512_castps_pd(sum));
  for (int j = 0; j < 8; ++j) std::memcpy(out + (s + j) * out_stride, &pairs[j], sizeof(double));
}
#endif

}  // namespace

template <int kForWrite, typename Read>
void HashGrid::ForEachBlockAhead(const float* table, const float* positions, size_t n, int level, Read&& read) const {
  alignas(64) uint32_t index[2][kBlock * 8];
  alignas(64) float weight[2][kBlock * 8];
  size_t count = std::min(kBlock, n), prefetched = 0;
  if (count == 0) return;
  BlockCorners(positions, count, level, index[0], weight[0]);
  PrefetchCorners<kForWrite>(table, index[0], count, &prefetched);
  for (size_t first = 0, cur = 0; first < n; cur = 1 - cur) {
    const size_t next = first + count, next_count = next < n ? std::min(kBlock, n - next) : 0;
    if (next_count > 0) BlockCorners(positions + 3 * next, next_count, level, index[1 - cur], weight[1 - cur]);
    read(first, count, index[cur], weight[cur], index[1 - cur], next_count);
    first = next;
    count = next_count;
  }
}

void HashGrid::ForwardPairs(const float* params, const float* positions, size_t n, int level, float* out,
                            int out_stride) const {
  ForEachBlockAhead</*kForWrite=*/0>(params, positions, n, level,
                                     [&](size_t first, size_t count, const uint32_t* index, const float* weight,
                                         const uint32_t* next_index, size_t next_count) {
                                       GatherPairs(params, index, weight, count, out + first * out_stride, out_stride,
                                                   next_index, next_count);
                                     });
}

void HashGrid::BackwardPairs(const float* positions, size_t n, int level, const float* d, int d_stride,
                             float* grads) const {
  ForEachBlockAhead</*kForWrite=*/1>(grads, positions, n, level,
                                     [&](size_t first, size_t count, const uint32_t* index, const float* weight,
                                         const uint32_t* next_index, size_t next_count) {
                                       ScatterPairs(index, weight, count, d + first * d_stride, d_stride, grads,
                                                    next_index, next_count);
                                     });
}

// 8 samples at a time, one vector of the 8 entries (a feature pair each) per corner, the weights
// repeated per pair; per feature the same multiply-adds in the same order as the scalar loop for the
// samples left over (so the features do not depend on where a block ends).
void HashGrid::GatherPairs(const float* params, const uint32_t* index, const float* weight, size_t count, float* out,
                           int out_stride, const uint32_t* next_index, size_t next_count) {
  size_t s = 0, prefetched = 0;
#ifdef __AVX512F__
  for (; s + 8 <= count; s += 8) {
    PrefetchCorners</*kForWrite=*/0>(params, next_index, std::min(s + 8, next_count), &prefetched);
    __m512 sum = _mm512_setzero_ps();
    for (int c = 0; c < 8; ++c) {
      const __m512 pairs = LoadTablePairs(params, index + c * kBlock + s);
      sum = _mm512_fmadd_ps(WeightPerPair(weight + c * kBlock + s), pairs, sum);
    }
    StorePairs(sum, out, s, out_stride);
  }
#endif
  for (; s < count; ++s) {
    PrefetchCorners</*kForWrite=*/0>(params, next_index, std::min(s + 1, next_count), &prefetched);
    float sum0 = 0.0f, sum1 = 0.0f;
    for (int c = 0; c < 8; ++c) {
      const float w = weight[c * kBlock + s];
      const float* entry = params + index[c * kBlock + s];
      sum0 += w * entry[0];
      sum1 += w * entry[1];
    }
    out[s * out_stride] = sum0;
    out[s * out_stride + 1] = sum1;
  }
  PrefetchCorners</*kForWrite=*/0>(params, next_index, next_count, &prefetched);
}

void HashGrid::ScatterPairs(const uint32_t* index, const float* weight, size_t count, const float* d, int d_stride,
                            float* grads, const uint32_t* next_index, size_t next_count) {
  size_t prefetched = 0;
  for (size_t s = 0; s < count; ++s) {
    PrefetchCorners</*kForWrite=*/1>(grads, next_index, std::min(s + 1, next_count), &prefetched);
#ifdef __SSE2__
    // Both features of an entry in one 64-bit load, multiply-add and store.
    const __m128 d01 = _mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(d + s * d_stride)));
    for (int c = 0; c < 8; ++c) {
      double* entry = reinterpret_cast<double*>(grads + index[c * kBlock + s]);
      const __m128 g = _mm_castpd_ps(_mm_load_sd(entry));
      const __m128 updated = _mm_add_ps(g, _mm_mul_ps(_mm_set1_ps(weight[c * kBlock + s]), d01));
      _mm_store_sd(entry, _mm_castps_pd(updated));
    }
#else
    for (int c = 0; c < 8; ++c) {
      float* entry = grads + index[c * kBlock + s];
      entry[0] += weight[c * kBlock + s] * d[s * d_stride];
      entry[1] += weight[c * kBlock + s] * d[s * d_stride + 1];
    }
#endif
  }
  PrefetchCorners</*kForWrite=*/1>(grads, next_index, next_count, &prefetched);
}

#ifdef __AVX512F__
namespace {

// Lane j of axis k is element 3 j + k of 16 interleaved positions (48 floats in three registers):
// first taken from the first two registers (indices 0-31), then, where it lies in the third, from
// there (index 16 + its place in the third; the other lanes keep their own, index j).
struct AxisLanes {
  alignas(64) int32_t from_first_two[3][16];
  alignas(64) int32_t from_third[3][16];
};
constexpr AxisLanes MakeAxisLanes() {
  AxisLanes out{};
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 16; ++j) {
      const int element = 3 * j + k;
      out.from_first_two[k][j] = element < 32 ? element : 0;
      out.from_third[k][j] = element >= 32 ? 16 + element - 32 : j;
    }
  }
  return out;
}
constexpr AxisLanes kAxisLanes = MakeAxisLanes();

}  // namespace
#endif

void HashGrid::BlockCorners(const float* positions, size_t count, int level, uint32_t* index,
                            float* weight, float* frac_out) const {
  const float scale = static_cast<float>(scales_[level]);
  alignas(64) uint32_t cell[3][kBlock];
  alignas(64) float frac[3][kBlock];
  size_t vectorised = 0;
#ifdef __AVX512F__
  // 16 samples at a time, their x, y, z picked out of three registers (the positions are
  // interleaved, which the compiler leaves to scalar code). max(x, 0) sends NaN to 0 as below.
  const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.0f), scale16 = _mm512_set1_ps(scale);
  for (; vectorised + 16 <= count; vectorised += 16) {
    const size_t s = vectorised;
    const float* xyz = positions + 3 * s;
    const __m512 v0 = _mm512_loadu_ps(xyz), v1 = _mm512_loadu_ps(xyz + 16), v2 = _mm512_loadu_ps(xyz + 32);
    for (int k = 0; k < 3; ++k) {
      const __m512 from01 = _mm512_permutex2var_ps(v0, _mm512_load_si512(kAxisLanes.from_first_two[k]), v1);
      const __m512 x = _mm512_permutex2var_ps(from01, _mm512_load_si512(kAxisLanes.from_third[k]), v2);
      const __m512 p = _mm512_mul_ps(_mm512_min_ps(_mm512_max_ps(x, zero), one), scale16);
      const __m512 floor_p = _mm512_roundscale_ps(p, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
      _mm512_store_si512(cell[k] + s, _mm512_cvttps_epu32(floor_p));
      _mm512_store_ps(frac[k] + s, _mm512_sub_ps(p, floor_p));
    }
  }
#endif
  for (size_t s = vectorised; s < count; ++s) {
    for (int k = 0; k < 3; ++k) {
      // Clamped into [0, 1], with NaN sent to 0 (std::clamp would pass it on, and a NaN cell
      // index is undefined behaviour): a bad position never indexes outside the tables.
      const float x = positions[3 * s + k];
      const float p = (x >= 0.0f ? std::min(x, 1.0f) : 0.0f) * scale;
      const float floor_p = std::floor(p);
      cell[k][s] = static_cast<uint32_t>(floor_p);
      frac[k][s] = p - floor_p;
    }
  }
  if (frac_out != nullptr) {
    for (int k = 0; k < 3; ++k) std::copy_n(frac[k], count, frac_out + k * kBlock);
  }
  // All 8 corners in one pass over the samples, from each axis's two sides: the x-y products once for
  // the 4 corners that share them, times the z side (the same products, in the same order, as
  // TrilinearWeights); the hash's y and z terms once per axis, the upper side's by adding the prime
  // ((y + 1) p = y p + p modulo 2^32), as the dense index's n y and n^2 z terms.
  for (size_t s = 0; s < count; ++s) {
    const float wx[2] = {1.0f - frac[0][s], frac[0][s]}, wy[2] = {1.0f - frac[1][s], frac[1][s]};
    const float wz[2] = {1.0f - frac[2][s], frac[2][s]};
    const float wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
    for (int c = 0; c < 8; ++c) weight[c * kBlock + s] = wxy[c & 3] * wz[c >> 2];
  }
  const uint32_t base = static_cast<uint32_t>(level_offsets_[level]);
  const uint32_t F = config_.features;
  if (dense_[level]) {
    const uint32_t n = vertices_per_axis_[level], last = n - 1;
    for (size_t s = 0; s < count; ++s) {
      const uint32_t x = cell[0][s], y = cell[1][s], z = cell[2][s];
      const uint32_t xs[2] = {std::min(x, last), std::min(x + 1, last)};
      const uint32_t ys[2] = {n * std::min(y, last), n * std::min(y + 1, last)};
      const uint32_t zs[2] = {n * n * std::min(z, last), n * n * std::min(z + 1, last)};
      for (int c = 0; c < 8; ++c) index[c * kBlock + s] = base + (xs[c & 1] + ys[(c >> 1) & 1] + zs[c >> 2]) * F;
    }
  } else {
    constexpr uint32_t kPrimeY = 2654435761u, kPrimeZ = 805459861u;
    const uint32_t mask = static_cast<uint32_t>(level_sizes_[level] - 1);
    for (size_t s = 0; s < count; ++s) {
      const uint32_t x = cell[0][s], y = cell[1][s] * kPrimeY, z = cell[2][s] * kPrimeZ;
      const uint32_t xs[2] = {x, x + 1}, ys[2] = {y, y + kPrimeY}, zs[2] = {z, z + kPrimeZ};
      for (int c = 0; c < 8; ++c) {
        index[c * kBlock + s] = base + ((xs[c & 1] ^ ys[(c >> 1) & 1] ^ zs[c >> 2]) & mask) * F;
      }
    }
  }
}

}  // namespace nerf
