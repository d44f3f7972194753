// What the AMX kernels share (dense_kernels_amx.cc, dense_kernels_amx_grad.cc): the tile
// configuration, the pass size and a dispatch on two flags. Internal to nerf_networks.
//
// NERF_HAVE_AMX is defined where the build has AMX-BF16 and AVX512-BF16 (-march with them) on Linux;
// elsewhere the kernels are stubs and AmxReady() is false.
#ifndef NERF_NETWORKS_AMX_TILES_H_
#define NERF_NETWORKS_AMX_TILES_H_

#if defined(__AMX_TILE__) && defined(__AMX_BF16__) && defined(__AVX512BF16__) && defined(__linux__)
#define NERF_HAVE_AMX 1

#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

namespace nerf {
namespace amx {

// Every tile is 16 rows of 64 bytes: C tiles (0-3) 16 x 16 fp32, A tiles (4, 5) 16 rows of 32
// bf16, B tiles (6, 7) 16 pairs of rows of 16 bf16 pairs (VNNI layout: B[p][j][e] is the factor
// of row 2p + e, column j).
struct alignas(64) TileConfig {
  uint8_t palette_id = 1;
  uint8_t start_row = 0;
  uint8_t reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};

inline void ConfigureTiles() {
  TileConfig config;
  for (int t = 0; t < 8; ++t) {
    config.colsb[t] = 64;
    config.rows[t] = 16;
  }
  _tile_loadconfig(&config);
}

constexpr size_t RoundUp(size_t x, size_t to) { return (x + to - 1) / to * to; }

// Samples per pass: the pass's bf16 operands stay in the core's L2 cache.
constexpr size_t kChunkSamples = 2048;

// Runs f(bool_constant<two_a>, bool_constant<two_b>).
template <typename F>
void DispatchPair(bool two_a, bool two_b, F&& f) {
  if (two_a && two_b) f(std::true_type(), std::true_type());
  if (two_a && !two_b) f(std::true_type(), std::false_type());
  if (!two_a && two_b) f(std::false_type(), std::true_type());
  if (!two_a && !two_b) f(std::false_type(), std::false_type());
}

}  // namespace amx
}  // namespace nerf

#endif  // AMX
#endif  // NERF_NETWORKS_AMX_TILES_H_
