#include "nerf/networks/dense_kernels_amx.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "nerf/networks/amx_tiles.h"

#ifdef NERF_HAVE_AMX
#include <cpuid.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "nerf/networks/bf16_packing.h"
#endif

namespace nerf {
namespace amx {

#ifdef NERF_HAVE_AMX

namespace {

using bf16::FirstLanes;

// ---- DenseApply: y (n x m, sample-major) = x (n x k) W^T, W = A (m x k) ----

// Stores C tile `tile` (16 samples from s0, outputs o0..o0 + 15) through the epilogue.
void StoreOutputTile(const float* c, size_t s0, size_t n, int o0, int m, DenseEpilogue epilogue, const float* post,
                     float* y) {
  const __mmask16 mask = FirstLanes(m - o0);
  const int rows = static_cast<int>(std::min<size_t>(16, n - s0));
  for (int r = 0; r < rows; ++r) {
    __m512 v = _mm512_load_ps(c + 16 * r);
    const size_t at = (s0 + r) * m + o0;
    if (epilogue == DenseEpilogue::kRelu) {
      v = _mm512_max_ps(v, _mm512_setzero_ps());
    } else if (epilogue == DenseEpilogue::kReluMask) {
      const __m512 p = _mm512_maskz_loadu_ps(mask, post + at);
      v = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(p, _mm512_setzero_ps(), _CMP_GT_OQ), v);
    }
    _mm512_mask_storeu_ps(y + at, mask, v);
  }
}

// The operands of one pass: xb holds each sample's inputs as kc bf16 (zero beyond k); wb, per
// 32-input chunk c and 16-output tile t, one B tile of 1 KiB; bb, per output tile, 16 rows of its bias.
struct ApplyOperands {
  const uint16_t* xb;
  int kc, chunks;
  const uint16_t* wb;
  int tiles;
  const float* bb;  // null: no bias
};

// C tiles (sample tile st [+1]) x (output tile t [+1]), over all input chunks, then stored.
template <bool kTwoSamples, bool kTwoOutputs>
void ApplyBlock(const ApplyOperands& op, size_t st, int t, size_t s_first, size_t n, int m,
                DenseEpilogue epilogue, const float* post, float* y) {
  if (op.bb) {
    _tile_loadd(0, op.bb + 256 * t, 64);
    if constexpr (kTwoOutputs) _tile_loadd(1, op.bb + 256 * (t + 1), 64);
    if constexpr (kTwoSamples) _tile_loadd(2, op.bb + 256 * t, 64);
    if constexpr (kTwoSamples && kTwoOutputs) _tile_loadd(3, op.bb + 256 * (t + 1), 64);
  } else {
    _tile_zero(0);
    if constexpr (kTwoOutputs) _tile_zero(1);
    if constexpr (kTwoSamples) _tile_zero(2);
    if constexpr (kTwoSamples && kTwoOutputs) _tile_zero(3);
  }
  const int x_stride = 2 * op.kc;  // bytes
  for (int c = 0; c < op.chunks; ++c) {
    const uint16_t* a = op.xb + 16 * st * op.kc + 32 * c;
    _tile_loadd(4, a, x_stride);
    if constexpr (kTwoSamples) _tile_loadd(5, a + 16 * op.kc, x_stride);
    const uint16_t* b = op.wb + 512 * (static_cast<size_t>(c) * op.tiles + t);
    _tile_loadd(6, b, 64);
    if constexpr (kTwoOutputs) _tile_loadd(7, b + 512, 64);
    _tile_dpbf16ps(0, 4, 6);
    if constexpr (kTwoOutputs) _tile_dpbf16ps(1, 4, 7);
    if constexpr (kTwoSamples) _tile_dpbf16ps(2, 5, 6);
    if constexpr (kTwoSamples && kTwoOutputs) _tile_dpbf16ps(3, 5, 7);
  }
  alignas(64) float c[256];
  const size_t s0 = s_first + 16 * st;
  _tile_stored(0, c, 64);
  StoreOutputTile(c, s0, n, 16 * t, m, epilogue, post, y);
  if constexpr (kTwoOutputs) {
    _tile_stored(1, c, 64);
    StoreOutputTile(c, s0, n, 16 * (t + 1), m, epilogue, post, y);
  }
  if constexpr (kTwoSamples) {
    _tile_stored(2, c, 64);
    StoreOutputTile(c, s0 + 16, n, 16 * t, m, epilogue, post, y);
  }
  if constexpr (kTwoSamples && kTwoOutputs) {
    _tile_stored(3, c, 64);
    StoreOutputTile(c, s0 + 16, n, 16 * (t + 1), m, epilogue, post, y);
  }
}

// B tile (c, t), row p: outputs 16 t.. of inputs 32 c + 2 p and the next, interleaved in pairs
// (zero beyond k and m). wb: chunks x tiles tiles of 512 bf16.
void PackWeightTiles(const float* A, int m, int k, int chunks, int tiles, uint16_t* wb) {
  std::fill_n(wb, static_cast<size_t>(chunks) * tiles * 512, 0);
  for (int c = 0; c < chunks; ++c) {
    for (int t = 0; t < tiles; ++t) {
      uint16_t* b = wb + 512 * (static_cast<size_t>(c) * tiles + t);
      for (int p = 0; p < 16 && 32 * c + 2 * p < k; ++p) {
        const int i = 32 * c + 2 * p;
        const float* first = A + static_cast<size_t>(i) * m + 16 * t;
        bf16::InterleaveToBf16(first, i + 1 < k ? first + m : nullptr, std::min(16, m - 16 * t), 16, b + 32 * p);
      }
    }
  }
}

// Per output tile, 16 rows of its bias (zero beyond m): the C tiles' starting values.
void PackBiasTiles(const float* bias, int m, int tiles, float* bb) {
  std::fill_n(bb, static_cast<size_t>(tiles) * 256, 0.0f);
  for (int t = 0; t < tiles; ++t) {
    for (int r = 0; r < 16; ++r) std::copy_n(bias + 16 * t, std::min(16, m - 16 * t), bb + 256 * t + 16 * r);
  }
}

// ---- DenseChainApply: 16 samples through every layer, C tiles 0..kTiles-1 one layer's outputs ----

// The C tiles of one layer for 16 samples (a: their inputs, 16 rows of kc bf16), over all input
// chunks, stored to c (kTiles x 256 floats): DenseApplyAmx's products for one sample tile.
template <int kTiles>
void ChainLayerTiles(const uint16_t* a, int kc, const uint16_t* wb, const float* bb, float* c) {
  static_assert(kTiles >= 1 && kTiles <= 4);
  if (bb) {
    _tile_loadd(0, bb, 64);
    if constexpr (kTiles > 1) _tile_loadd(1, bb + 256, 64);
    if constexpr (kTiles > 2) _tile_loadd(2, bb + 512, 64);
    if constexpr (kTiles > 3) _tile_loadd(3, bb + 768, 64);
  } else {
    _tile_zero(0);
    if constexpr (kTiles > 1) _tile_zero(1);
    if constexpr (kTiles > 2) _tile_zero(2);
    if constexpr (kTiles > 3) _tile_zero(3);
  }
  for (int chunk = 0; chunk < kc / 32; ++chunk) {
    _tile_loadd(4, a + 32 * chunk, 2 * kc);
    const uint16_t* b = wb + 512 * static_cast<size_t>(chunk) * kTiles;
    _tile_loadd(5, b, 64);
    _tile_dpbf16ps(0, 4, 5);
    if constexpr (kTiles > 1) {
      _tile_loadd(6, b + 512, 64);
      _tile_dpbf16ps(1, 4, 6);
    }
    if constexpr (kTiles > 2) {
      _tile_loadd(7, b + 1024, 64);
      _tile_dpbf16ps(2, 4, 7);
    }
    if constexpr (kTiles > 3) {
      _tile_loadd(5, b + 1536, 64);
      _tile_dpbf16ps(3, 4, 5);
    }
  }
  _tile_stored(0, c, 64);
  if constexpr (kTiles > 1) _tile_stored(1, c + 256, 64);
  if constexpr (kTiles > 2) _tile_stored(2, c + 512, 64);
  if constexpr (kTiles > 3) _tile_stored(3, c + 768, 64);
}

// A chain's layers packed for the tiles: per layer its inputs' width in bf16 (kc, a multiple of 32),
// its output tiles, and where its B tiles and bias rows start in wb and bb.
struct PackedChain {
  struct Layer {
    int kc, tiles;
    size_t wb, bb;
    bool bias;
  };
  std::vector<Layer> layers;
  std::vector<uint16_t> wb;
  std::vector<float> bb;
};

void PackChain(const DenseChainLayer* layers, int n_layers, PackedChain* chain) {
  chain->layers.resize(n_layers);
  size_t wb_size = 0, bb_size = 0;
  for (int l = 0; l < n_layers; ++l) {
    PackedChain::Layer& p = chain->layers[l];
    p.kc = static_cast<int>(RoundUp(layers[l].in, 32));
    p.tiles = (layers[l].out + 15) / 16;
    p.wb = wb_size;
    p.bb = bb_size;
    p.bias = layers[l].bias != nullptr;
    wb_size += static_cast<size_t>(p.kc / 32) * p.tiles * 512;
    bb_size += static_cast<size_t>(p.tiles) * 256;
  }
  chain->wb.resize(wb_size);
  chain->bb.resize(bb_size);
  for (int l = 0; l < n_layers; ++l) {
    const PackedChain::Layer& p = chain->layers[l];
    PackWeightTiles(layers[l].weight, layers[l].out, layers[l].in, p.kc / 32, p.tiles, chain->wb.data() + p.wb);
    if (p.bias) PackBiasTiles(layers[l].bias, layers[l].out, p.tiles, chain->bb.data() + p.bb);
  }
}

// A hidden layer's 16 rows of outputs (c: `tiles` C tiles) through ReLU, rounded to bf16 as the next
// layer's input rows (next_kc wide; columns beyond this layer's tiles zero).
void ReluToNextInput(const float* c, int tiles, int next_kc, uint16_t* next) {
  for (int r = 0; r < 16; ++r) {
    uint16_t* row = next + r * next_kc;
    for (int t = 0; t < tiles; ++t) {
      const __m512 v = _mm512_max_ps(_mm512_load_ps(c + 256 * t + 16 * r), _mm512_setzero_ps());
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(row + 16 * t), (__m256i)_mm512_cvtneps_pbh(v));
    }
    std::fill(row + 16 * tiles, row + next_kc, 0);
  }
}

}  // namespace

bool AmxReady() {
  static const bool ready = [] {
    unsigned eax, ebx, ecx, edx;
    if (!__get_cpuid_count(7, 0, &eax, &ebx, &ecx, &edx)) return false;
    const bool amx_bf16 = edx & (1u << 22), amx_tile = edx & (1u << 24);
    constexpr long kArchReqXcompPerm = 0x1023, kXfeatureXtiledata = 18;
    return amx_bf16 && amx_tile && syscall(SYS_arch_prctl, kArchReqXcompPerm, kXfeatureXtiledata) == 0;
  }();
  return ready;
}

void DenseApplyAmx(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                   DenseEpilogue epilogue, const float* post, float* y) {
  const int kc = static_cast<int>(RoundUp(k, 32)), chunks = kc / 32, tiles = (m + 15) / 16;
  thread_local std::vector<uint16_t> xb, wb;
  thread_local std::vector<float> bb;
  wb.resize(static_cast<size_t>(chunks) * tiles * 512);
  PackWeightTiles(A, m, k, chunks, tiles, wb.data());
  if (bias) {
    bb.resize(static_cast<size_t>(tiles) * 256);
    PackBiasTiles(bias, m, tiles, bb.data());
  }
  xb.resize(kChunkSamples * kc);
  ConfigureTiles();
  for (size_t first = 0; first < n; first += kChunkSamples) {
    const size_t count = std::min(kChunkSamples, n - first), sample_tiles = (count + 15) / 16;
    if (k == kc) {  // the chunk's inputs are already laid out as xb: one flat conversion
      const float* from = x + first * k;
      uint16_t* to = xb.data();
      for (size_t i = 0; i < count * k; i += 16) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(to + i), (__m256i)_mm512_cvtneps_pbh(_mm512_loadu_ps(from + i)));
      }
    } else {
      for (size_t s = 0; s < count; ++s) bf16::ConvertToBf16(x + (first + s) * k, k, kc / 2, xb.data() + s * kc);
    }
    std::fill(xb.data() + count * kc, xb.data() + 16 * sample_tiles * kc, 0);
    const ApplyOperands op{xb.data(), kc, chunks, wb.data(), tiles, bias ? bb.data() : nullptr};
    for (size_t st = 0; st < sample_tiles; st += 2) {
      for (int t = 0; t < tiles; t += 2) {
        DispatchPair(st + 1 < sample_tiles, t + 1 < tiles, [&](auto two_samples, auto two_outputs) {
          ApplyBlock<decltype(two_samples)::value, decltype(two_outputs)::value>(op, st, t, first, n, m, epilogue,
                                                                                 post, y);
        });
      }
    }
  }
  _tile_release();
}

void DenseChainApplyAmx(const DenseChainLayer* layers, int n_layers, const float* x, size_t n, float* y) {
  thread_local PackedChain chain;
  PackChain(layers, n_layers, &chain);
  // Two 16-row activation buffers (a layer's input, then the next's) and the C tiles' outputs.
  alignas(64) uint16_t a[2][16 * 256];
  alignas(64) float c[4 * 256];
  const int in0 = layers[0].in, kc0 = chain.layers[0].kc, out_last = layers[n_layers - 1].out;
  ConfigureTiles();
  for (size_t s0 = 0; s0 < n; s0 += 16) {
    const int rows = static_cast<int>(std::min<size_t>(16, n - s0));
    for (int r = 0; r < 16; ++r) {
      uint16_t* row = a[0] + r * kc0;
      if (r < rows) {
        bf16::ConvertToBf16(x + (s0 + r) * in0, in0, kc0 / 2, row);
      } else {
        std::fill_n(row, kc0, 0);
      }
    }
    for (int l = 0; l < n_layers; ++l) {
      const PackedChain::Layer& p = chain.layers[l];
      const uint16_t* in = a[l % 2];
      const uint16_t* wb = chain.wb.data() + p.wb;
      const float* bias = p.bias ? chain.bb.data() + p.bb : nullptr;
      switch (p.tiles) {
        case 1: ChainLayerTiles<1>(in, p.kc, wb, bias, c); break;
        case 2: ChainLayerTiles<2>(in, p.kc, wb, bias, c); break;
        case 3: ChainLayerTiles<3>(in, p.kc, wb, bias, c); break;
        default: ChainLayerTiles<4>(in, p.kc, wb, bias, c); break;
      }
      if (l + 1 < n_layers) {
        ReluToNextInput(c, p.tiles, chain.layers[l + 1].kc, a[(l + 1) % 2]);
        continue;
      }
      for (int t = 0; t < p.tiles; ++t) {  // the outputs, as DenseApplyAmx's kNone epilogue stores them
        const __mmask16 mask = FirstLanes(out_last - 16 * t);
        for (int r = 0; r < rows; ++r) {
          _mm512_mask_storeu_ps(y + (s0 + r) * out_last + 16 * t, mask, _mm512_load_ps(c + 256 * t + 16 * r));
        }
      }
    }
  }
  _tile_release();
}

#else  // no AMX in this build

bool AmxReady() { return false; }

void DenseApplyAmx(const float*, const float*, int, int, const float*, size_t, DenseEpilogue, const float*, float*) {
  throw std::logic_error("DenseApplyAmx: this build has no AMX (check AmxReady() first)");
}

void DenseChainApplyAmx(const DenseChainLayer*, int, const float*, size_t, float*) {
  throw std::logic_error("DenseChainApplyAmx: this build has no AMX (check AmxReady() first)");
}

#endif

}  // namespace amx
}  // namespace nerf
