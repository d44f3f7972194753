// Multiresolution hash encoding (Mueller et al. 2022, "Instant Neural Graphics Primitives").
//
// L levels with resolutions growing geometrically from base_resolution to finest_resolution; each
// level stores F features per grid vertex in a table of at most 2^log2_table_size entries, indexed
// densely where the level's vertices fit and by the spatial hash (x * 1) ^ (y * 2654435761) ^
// (z * 805459861) otherwise. A position in [0, 1]^3 gets, per level, the trilinear interpolation of
// its cell's 8 vertex features: L * F outputs.
//
// Parameters (the tables) live in a caller-owned flat buffer. The backward is a scatter of
// weight * d_feature into the gradient buffer; threads split it by level, so no two threads ever
// write the same entry.
#ifndef NERF_ENCODINGS_HASH_GRID_H_
#define NERF_ENCODINGS_HASH_GRID_H_

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "nerf/core/options.h"

namespace nerf {

struct HashGridConfig {
  int levels = 16;                  // L
  int features = 2;                 // F per level
  int log2_table_size = 19;         // T = 2^19 entries per level at most
  int base_resolution = 16;         // N_min
  double finest_resolution = 2048;  // N_max
  void Check() const;               // throws InputError naming the option
  int output_dims() const { return levels * features; }
};

// The options' keys, ranges and help (nerf/core/options.h).
template <typename V>
void VisitOptions(V& v, HashGridConfig* c) {
  v.Number("levels", &c->levels, 1, 32, "resolution levels L of the hash encoding");
  v.Number("features", &c->features, 1, 8, "features F per level");
  v.Number("log2_table_size", &c->log2_table_size, 4, 24,
           "log2 of the entries T per level (levels with fewer vertices are stored densely)");
  v.Number("base_resolution", &c->base_resolution, 2, 1 << 16, "coarsest level's resolution N_min");
  v.Number("finest_resolution", &c->finest_resolution, 2, 1 << 20,
           "finest level's resolution N_max (>= base_resolution); levels grow geometrically between");
}

// Trilinear interpolation weights of the 8 cell corners (corner bit k of c selects axis k's upper
// side) from the fractional position f in [0, 1]^3; templated so tests can differentiate it.
struct TrilinearWeights {
  template <typename T>
  void operator()(const T* f, T* w) const {
    for (int c = 0; c < 8; ++c) {
      T weight = T(1);
      for (int k = 0; k < 3; ++k) weight *= ((c >> k) & 1) ? f[k] : T(1) - f[k];
      w[c] = weight;
    }
  }
};

class HashGrid {
 public:
  explicit HashGrid(const HashGridConfig& config);

  const HashGridConfig& config() const { return config_; }
  size_t n_params() const { return level_offsets_.back(); }
  double resolution(int level) const { return scales_[level]; }
  size_t level_offset(int level) const { return level_offsets_[level]; }
  size_t level_entries(int level) const { return level_sizes_[level]; }

  // U(-1e-4, 1e-4), as instant-ngp.
  void Initialize(uint64_t seed, float* params) const;

  // For up to kBlock positions at one level: the 8 cell corners' table entries (indices into params,
  // already times F) and their trilinear weights (the products TrilinearWeights forms), corner-major
  // (index[c * kBlock + s]), written as loops over the samples so that the compiler vectorises them.
  static constexpr size_t kBlock = 256;
  // frac (if not null): 3 x kBlock, each sample's fractional position in its cell (axis-major).
  void BlockCorners(const float* positions, size_t count, int level, uint32_t* index, float* weight,
                    float* frac = nullptr) const;

  // positions: 3 x n (sample-major), features: (L * F) x n column-major.
  // Level by level, so that one level's table stays in cache while the n samples read it, and in
  // blocks whose corner indices are computed first: the gathers that follow are independent loads
  // the core can overlap, instead of a chain of cache misses. Callers pass a few thousand samples
  // at a time, so that the features written at each level stay in cache too (FastModel).
  template <typename T>
  void Forward(const T* params, const float* positions, size_t n, T* features) const {
    const int F = config_.features;
    const int dims = config_.output_dims();
    alignas(64) uint32_t index[kBlock * 8];
    alignas(64) float weight[kBlock * 8];
    for (int l = 0; l < config_.levels; ++l) {
      if constexpr (std::is_same_v<T, float>) {
        if (F == 2) {  // the default: both features of a corner in one load
          ForwardPairs(params, positions, n, l, features + l * F, dims);
          continue;
        }
      }
      for (size_t first = 0; first < n; first += kBlock) {
        const size_t count = std::min(kBlock, n - first);
        BlockCorners(positions + 3 * first, count, l, index, weight);
        T* out = features + first * dims + l * F;
        for (size_t s = 0; s < count; ++s) {
          for (int f = 0; f < F; ++f) {
            T sum = T(0);
            for (int c = 0; c < 8; ++c) sum += T(weight[c * kBlock + s]) * params[index[c * kBlock + s] + f];
            out[s * dims + f] = sum;
          }
        }
      }
    }
  }
  // grads += (d features / d params)^T d_features, for the levels l = level_first, level_first +
  // level_stride, ... (callers give each thread its own levels).
  template <typename T>
  void Backward(const float* positions, size_t n, const T* d_features, T* grads, int level_first,
                int level_stride) const {
    const int F = config_.features;
    const int dims = config_.output_dims();
    alignas(64) uint32_t index[kBlock * 8];
    alignas(64) float weight[kBlock * 8];
    for (int l = level_first; l < config_.levels; l += level_stride) {
      if constexpr (std::is_same_v<T, float>) {
        if (F == 2) {  // the default: one 8-byte read-modify-write per corner
          BackwardPairs(positions, n, l, d_features + l * F, dims, grads);
          continue;
        }
      }
      for (size_t first = 0; first < n; first += kBlock) {
        const size_t count = std::min(kBlock, n - first);
        BlockCorners(positions + 3 * first, count, l, index, weight);
        for (size_t s = 0; s < count; ++s) {
          const T* d = d_features + (first + s) * dims + l * F;
          for (int c = 0; c < 8; ++c) {
            for (int f = 0; f < F; ++f) grads[index[c * kBlock + s] + f] += T(weight[c * kBlock + s]) * d[f];
          }
        }
      }
    }
  }

  // d_positions += (d features / d positions)^T d_features: per level, the trilinear weights'
  // derivatives (d w_c / d f_k: TrilinearWeights' products with the k-th factor replaced by its
  // sign) times the corner entries and the level's resolution. Positions outside [0, 1] (clamped
  // by the encoding) get no gradient along the clamped axis. d_positions: 3 x n, sample-major.
  template <typename T>
  void PositionBackward(const T* params, const float* positions, size_t n, const T* d_features,
                        T* d_positions) const {
    const int F = config_.features;
    const int dims = config_.output_dims();
    alignas(64) uint32_t index[kBlock * 8];
    alignas(64) float weight[kBlock * 8];
    alignas(64) float frac[3 * kBlock];
    for (int l = 0; l < config_.levels; ++l) {
      const T scale = T(scales_[l]);
      for (size_t first = 0; first < n; first += kBlock) {
        const size_t count = std::min(kBlock, n - first);
        BlockCorners(positions + 3 * first, count, l, index, weight, frac);
        if constexpr (std::is_same_v<T, float>) {
          PrefetchEntries(params, index, count);
          if (F == 2) {  // the default: corner by corner over the block, so the arithmetic vectorises
            PositionGradientPairs(params, index, frac, count, d_features + first * dims + l * F, dims,
                                  static_cast<float>(scales_[l]), positions + 3 * first, d_positions + 3 * first);
            continue;
          }
        }
        for (size_t s = 0; s < count; ++s) {
          const T* d = d_features + (first + s) * dims + l * F;
          const float f[3] = {frac[s], frac[kBlock + s], frac[2 * kBlock + s]};
          T g[3] = {T(0), T(0), T(0)};
          for (int c = 0; c < 8; ++c) {
            T dot = T(0);  // d loss / d w_c
            for (int j = 0; j < F; ++j) dot += d[j] * params[index[c * kBlock + s] + j];
            float side[3];
            for (int k = 0; k < 3; ++k) side[k] = ((c >> k) & 1) ? f[k] : 1.0f - f[k];
            for (int k = 0; k < 3; ++k) {
              const float sign = ((c >> k) & 1) ? 1.0f : -1.0f;
              g[k] += dot * T(sign * side[(k + 1) % 3] * side[(k + 2) % 3]);
            }
          }
          T* out = d_positions + 3 * (first + s);
          for (int k = 0; k < 3; ++k) {
            const float x = positions[3 * (first + s) + k];
            if (x >= 0.0f && x <= 1.0f) out[k] += g[k] * scale;
          }
        }
      }
    }
  }

 private:
  // Prefetches the table entries of one block's 8 corners before they are read (PositionBackward;
  // the float F = 2 Forward and Backward prefetch one block ahead instead, ForEachBlockAhead). The
  // hashed levels' entries are random reads into tables of megabytes; without being told, the core
  // overlaps only the misses of the few samples its reorder window holds. Fern (96 depth steps):
  // the field's thread time per frame fell 27-30 % (build/bench/render_profile); lego training,
  // 150 steps of build/bench/fast_profile: 1.20-1.29 against 1.00-1.13 M samples per second.
  static void PrefetchEntries(const float* table, const uint32_t* index, size_t count) {
    for (size_t s = 0; s < count; ++s) {  // in the order the samples are then read
      for (int c = 0; c < 8; ++c) __builtin_prefetch(table + index[c * kBlock + s]);
    }
  }
  // PositionBackward's float F = 2 case for one block at one level (the same products).
  static void PositionGradientPairs(const float* params, const uint32_t* index, const float* frac, size_t count,
                                    const float* d, int d_stride, float scale, const float* positions,
                                    float* d_positions) {
    alignas(64) float g[3][kBlock] = {};
    for (int c = 0; c < 8; ++c) {
      const bool ux = c & 1, uy = (c >> 1) & 1, uz = (c >> 2) & 1;
      const float sx = ux ? 1.0f : -1.0f, sy = uy ? 1.0f : -1.0f, sz = uz ? 1.0f : -1.0f;
      for (size_t s = 0; s < count; ++s) {
        const float* entry = params + index[c * kBlock + s];
        const float dot = d[s * d_stride] * entry[0] + d[s * d_stride + 1] * entry[1];
        const float fx = frac[s], fy = frac[kBlock + s], fz = frac[2 * kBlock + s];
        const float wx = ux ? fx : 1.0f - fx, wy = uy ? fy : 1.0f - fy, wz = uz ? fz : 1.0f - fz;
        g[0][s] += dot * sx * wy * wz;
        g[1][s] += dot * sy * wx * wz;
        g[2][s] += dot * sz * wx * wy;
      }
    }
    for (size_t s = 0; s < count; ++s) {
      for (int k = 0; k < 3; ++k) {
        const float x = positions[3 * s + k];
        if (x >= 0.0f && x <= 1.0f) d_positions[3 * s + k] += g[k][s] * scale;
      }
    }
  }
  // Forward and Backward of one level for float tables with F = 2 (the default), block by block.
  // Each block's corners are computed one block ahead, and the table entries of the next block are
  // prefetched while the current one is read: the gathers' arithmetic overlaps the next block's
  // cache misses, which a prefetch of the whole block before its reads would wait for.
  void ForwardPairs(const float* params, const float* positions, size_t n, int level, float* out, int out_stride) const;
  void BackwardPairs(const float* positions, size_t n, int level, const float* d, int d_stride, float* grads) const;
  // Their loop: read(first, count, index, weight, next_index, next_count) for each block of one level,
  // with the next block's corners already computed and the first block's entries prefetched.
  template <int kForWrite, typename Read>
  void ForEachBlockAhead(const float* table, const float* positions, size_t n, int level, Read&& read) const;
  // out[s * out_stride + {0, 1}] = sum over the 8 corners of weight * entry[{0, 1}], for one block,
  // prefetching the entries of the next block's next_count samples.
  static void GatherPairs(const float* params, const uint32_t* index, const float* weight, size_t count, float* out,
                          int out_stride, const uint32_t* next_index, size_t next_count);
  // grads[index + {0, 1}] += weight * d[{0, 1}] for one block's 8 corners, prefetching the next
  // block's entries.
  static void ScatterPairs(const uint32_t* index, const float* weight, size_t count, const float* d, int d_stride,
                           float* grads, const uint32_t* next_index, size_t next_count);

  HashGridConfig config_;
  std::vector<double> scales_;
  std::vector<uint32_t> vertices_per_axis_;
  std::vector<bool> dense_;
  std::vector<size_t> level_sizes_;    // entries per level
  std::vector<size_t> level_offsets_;  // in floats, L + 1 values
};

}  // namespace nerf

#endif  // NERF_ENCODINGS_HASH_GRID_H_
