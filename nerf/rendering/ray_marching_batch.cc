// MarchSegments: MarchSegment on many rays, 16 at a time with AVX-512.
//
// One ray's march is a chain of dependent steps (lattice point -> cell -> occupancy lookup -> block
// exit -> next lattice point) with branches that do not predict, so marching rays one by one leaves
// the core waiting. Here each of 16 lanes marches its own ray through the same steps, branch-free
// under masks; a lane whose ray is done takes the next one. Every value is computed by the same
// operations as in MarchSegment (whose straight part uses explicit fused multiply-adds for this), so
// the kept samples and the indices reached are the same bit for bit (ray_marching_test.cc).
#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "nerf/rendering/ray_marching.h"

// GCC 12's AVX-512 headers start some conversions from _mm512_undefined_*, which
// -Wmaybe-uninitialized reports once inlined: a false positive of those headers.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace nerf {
namespace {

void MarchSegmentsOneByOne(const Ray<float>* rays, const RayLattice* lattices, const int* slots, int begin, int n,
                           int* indices, const SamplingBox& box, const OccupancyGrid& grid, int max_samples,
                           float* params_out, int* counts) {
  for (int a = begin; a < n; ++a) {
    const int k = slots[a];
    counts[a] = MarchSegment(rays[k], lattices[k], &indices[k], box, grid, max_samples,
                             params_out ? params_out + static_cast<size_t>(a) * max_samples : nullptr);
  }
}

#ifdef __AVX512F__

// Per ray, what its lane needs (structure of arrays, so that a lane takes a ray with expand-loads).
struct LaneInputs {
  enum Field {
    kOriginX, kOriginY, kOriginZ,  // the ray
    kDirX, kDirY, kDirZ,
    kCellOriginX, kCellOriginY, kCellOriginZ,  // the ray in cell units, as MarchSegment
    kInvCellDirX, kInvCellDirY, kInvCellDirZ,
    kFirst, kStep, kEnd, kStraightEnd,  // the lattice
    kTOfParam,                          // t = parameter * this (1 in a box)
    kStraightEndT,                      // straight_end / param_per_t
    kParamPerT, kInvStep,
    kFields
  };
  std::vector<float> field[kFields];
  std::vector<int> index;
  void Resize(int n) {
    for (auto& f : field) f.resize(n);
    index.resize(n);
  }
};

void FillLaneInputs(const Ray<float>* rays, const RayLattice* lattices, const int* slots, int n, const int* indices,
                    const SamplingBox& box, int res, LaneInputs* in) {
  in->Resize(n);
  const Eigen::Vector3f extent = box.max - box.min;
  for (int a = 0; a < n; ++a) {
    const Ray<float>& ray = rays[slots[a]];
    const RayLattice& lattice = lattices[slots[a]];
    auto set = [&](int field, float v) { in->field[field][a] = v; };
    for (int k = 0; k < 3; ++k) {
      set(LaneInputs::kOriginX + k, ray.origin[k]);
      set(LaneInputs::kDirX + k, ray.direction[k]);
      set(LaneInputs::kCellOriginX + k, (ray.origin[k] - box.min[k]) / extent[k] * res);
      const bool moves = std::abs(ray.direction[k]) >= 1e-12f;
      set(LaneInputs::kInvCellDirX + k, moves ? extent[k] / (ray.direction[k] * res) : 0.0f);
    }
    const float param_per_t = lattice.contracted ? 1.0f / lattice.inv_norm : 1.0f;
    const float straight_end = lattice.contracted ? lattice.inner : lattice.end;
    set(LaneInputs::kFirst, lattice.first);
    set(LaneInputs::kStep, lattice.step);
    set(LaneInputs::kEnd, lattice.end);
    set(LaneInputs::kStraightEnd, straight_end);
    set(LaneInputs::kTOfParam, lattice.contracted ? lattice.inv_norm : 1.0f);
    set(LaneInputs::kStraightEndT, straight_end / param_per_t);
    set(LaneInputs::kParamPerT, param_per_t);
    set(LaneInputs::kInvStep, 1.0f / lattice.step);
    in->index[a] = indices[slots[a]];
  }
}

// OccupancyGrid::EmptyBlockSize of the cells (x, y, z) in `lanes` (all inside the grid).
__m512i EmptyBlockSizes(const OccupancyGrid::LookupTables& t, __m512i x, __m512i y, __m512i z, __mmask16 lanes) {
  const __m512i three = _mm512_set1_epi32(3);
  const __m512i bps = _mm512_set1_epi32(t.bricks_per_side);
  const __m512i brick_index = _mm512_add_epi32(
      _mm512_mullo_epi32(_mm512_add_epi32(_mm512_mullo_epi32(_mm512_srli_epi32(z, 2), bps), _mm512_srli_epi32(y, 2)),
                         bps),
      _mm512_srli_epi32(x, 2));
  const __m512i bit_z = _mm512_slli_epi32(_mm512_and_si512(z, three), 4);
  const __m512i bit_y = _mm512_slli_epi32(_mm512_and_si512(y, three), 2);
  const __m512i bit = _mm512_or_si512(_mm512_or_si512(bit_z, bit_y), _mm512_and_si512(x, three));
  // The 64-bit words in two halves of 8 lanes.
  __mmask16 occupied = 0, in_block_of_two = 0, brick_nonzero = 0;
  for (int half = 0; half < 2; ++half) {
    const __mmask8 m = static_cast<__mmask8>(lanes >> (8 * half));
    const __m256i idx = half ? _mm512_extracti64x4_epi64(brick_index, 1) : _mm512_castsi512_si256(brick_index);
    const __m512i word = _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), m, idx, t.bricks, 8);
    const __m512i b = _mm512_cvtepu32_epi64(half ? _mm512_extracti64x4_epi64(bit, 1) : _mm512_castsi512_si256(bit));
    const __m512i one = _mm512_set1_epi64(1);
    const __mmask8 occ = _mm512_test_epi64_mask(_mm512_srlv_epi64(word, b), one);
    const __m512i corner = _mm512_and_si512(b, _mm512_set1_epi64(0b101010));
    const __m512i block = _mm512_sllv_epi64(_mm512_set1_epi64(0x330033), corner);
    const __mmask8 two = _mm512_test_epi64_mask(word, block);
    const __mmask8 nonzero = _mm512_test_epi64_mask(word, word);
    occupied |= static_cast<__mmask16>(occ) << (8 * half);
    in_block_of_two |= static_cast<__mmask16>(two) << (8 * half);
    brick_nonzero |= static_cast<__mmask16>(nonzero) << (8 * half);
  }
  __m512i size = _mm512_set1_epi32(2);
  size = _mm512_mask_mov_epi32(size, in_block_of_two, _mm512_set1_epi32(1));
  size = _mm512_mask_mov_epi32(size, occupied, _mm512_setzero_si512());
  // Empty bricks: the first coarser level whose block holds an occupied cell.
  __mmask16 searching = lanes & ~brick_nonzero;
  for (int k = t.first_flag_level; k < t.levels && searching; ++k) {
    const __m512i blocks = _mm512_set1_epi32(t.level_blocks[k]);
    const __m128i shift = _mm_cvtsi32_si128(k);
    const __m512i index = _mm512_add_epi32(
        _mm512_set1_epi32(t.level_offsets[k]),
        _mm512_add_epi32(_mm512_mullo_epi32(_mm512_add_epi32(_mm512_mullo_epi32(_mm512_srl_epi32(z, shift), blocks),
                                                             _mm512_srl_epi32(y, shift)),
                                            blocks),
                         _mm512_srl_epi32(x, shift)));
    const __m512i flags = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), searching, index, t.block_occupied, 1);
    const __mmask16 found = _mm512_mask_test_epi32_mask(searching, flags, _mm512_set1_epi32(0xff));
    size = _mm512_mask_mov_epi32(size, found, _mm512_set1_epi32(1 << (k - 1)));
    searching &= ~found;
  }
  size = _mm512_mask_mov_epi32(size, searching, _mm512_set1_epi32(1 << (t.levels - 1)));
  return size;
}

// The cells of the lattice points at `param` of the lanes' rays, as MarchSegment's CellOf; returns
// the lanes of `lanes` whose point is inside the grid.
__mmask16 LatticePointCells(const __m512* f, __m512 param, const SamplingBox& box, int res, __mmask16 lanes,
                            __m512i* cell) {
  const __m512 t = _mm512_mul_ps(param, f[LaneInputs::kTOfParam]);
  const __m512 res_f = _mm512_set1_ps(static_cast<float>(res));
  __mmask16 inside = lanes;
  for (int k = 0; k < 3; ++k) {
    const __m512 x = _mm512_fmadd_ps(t, f[LaneInputs::kDirX + k], f[LaneInputs::kOriginX + k]);
    const __m512 unit =
        _mm512_div_ps(_mm512_sub_ps(x, _mm512_set1_ps(box.min[k])), _mm512_set1_ps(box.max[k] - box.min[k]));
    cell[k] = _mm512_cvttps_epi32(_mm512_mul_ps(unit, res_f));
    inside &= _mm512_cmpge_epi32_mask(cell[k], _mm512_setzero_si512()) &
              _mm512_cmplt_epi32_mask(cell[k], _mm512_set1_epi32(res));
  }
  return inside;
}

// Lattice points from `param` to the first one past the exit of each lane's empty block (`size`
// cells per side around `cell`), at least 1, as MarchSegment.
__m512i PointsToBlockExit(const __m512* f, const __m512i* cell, __m512i size, __m512 param) {
  __m512 t_exit = f[LaneInputs::kStraightEndT];
  const __m512i block_mask = _mm512_sub_epi32(_mm512_setzero_si512(), size);  // ~(size - 1)
  for (int k = 0; k < 3; ++k) {
    const __m512 dir = f[LaneInputs::kDirX + k];
    const __mmask16 moves = _mm512_cmp_ps_mask(_mm512_abs_ps(dir), _mm512_set1_ps(1e-12f), _CMP_GE_OQ);
    const __m512 inv = f[LaneInputs::kInvCellDirX + k];
    const __m512i first = _mm512_and_si512(cell[k], block_mask);
    const __mmask16 forward = _mm512_cmp_ps_mask(inv, _mm512_setzero_ps(), _CMP_GT_OQ);
    const __m512 plane = _mm512_cvtepi32_ps(_mm512_mask_add_epi32(first, forward, first, size));
    const __m512 candidate = _mm512_mul_ps(_mm512_sub_ps(plane, f[LaneInputs::kCellOriginX + k]), inv);
    // std::min(t_exit, candidate): candidate only where it is smaller.
    t_exit = _mm512_mask_mov_ps(t_exit, moves & _mm512_cmp_ps_mask(candidate, t_exit, _CMP_LT_OQ), candidate);
  }
  const __m512 points = _mm512_fmadd_ps(_mm512_fmsub_ps(t_exit, f[LaneInputs::kParamPerT], param),
                                        f[LaneInputs::kInvStep], _mm512_set1_ps(-1e-3f));
  return _mm512_max_epi32(_mm512_set1_epi32(1),
                          _mm512_cvttps_epi32(_mm512_roundscale_ps(points, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC)));
}

// The lowest `count` set bits of mask.
__mmask16 LowestBits(__mmask16 mask, int count) {
  __mmask16 kept = 0;
  for (int c = 0; c < count && mask; ++c) {
    const __mmask16 lowest = mask & static_cast<__mmask16>(-mask);
    kept |= lowest;
    mask &= ~lowest;
  }
  return kept;
}

#endif  // __AVX512F__

}  // namespace

void MarchSegments(const Ray<float>* rays, const RayLattice* lattices, const int* slots, int n, int* indices,
                   const SamplingBox& box, const OccupancyGrid& grid, int max_samples, float* params_out,
                   int* counts) {
#ifndef __AVX512F__
  MarchSegmentsOneByOne(rays, lattices, slots, 0, n, indices, box, grid, max_samples, params_out, counts);
#else
  if (n < 16 || max_samples <= 0) {
    MarchSegmentsOneByOne(rays, lattices, slots, 0, n, indices, box, grid, max_samples, params_out, counts);
    return;
  }
  const OccupancyGrid::LookupTables tables = grid.lookup_tables();
  const int res = tables.resolution;
  thread_local LaneInputs in;
  FillLaneInputs(rays, lattices, slots, n, indices, box, res, &in);
  thread_local std::vector<char> beyond_straight;  // per ray: points beyond the unit cube left
  beyond_straight.assign(n, 0);

  // Lane state: the ray (a), its lattice index and its count of kept samples, and its inputs.
  __m512 f[LaneInputs::kFields];
  for (auto& v : f) v = _mm512_setzero_ps();
  __m512i ray = _mm512_setzero_si512(), index = _mm512_setzero_si512(), count = _mm512_setzero_si512();
  __mmask16 active = 0;
  int next = 0;
  const __m512i lane_order = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  auto take_rays = [&](__mmask16 free_lanes) {
    const __mmask16 taking = LowestBits(free_lanes, n - next);
    if (!taking) return;
    for (int k = 0; k < LaneInputs::kFields; ++k) f[k] = _mm512_mask_expandloadu_ps(f[k], taking, &in.field[k][next]);
    index = _mm512_mask_expandloadu_epi32(index, taking, &in.index[next]);
    ray = _mm512_mask_expand_epi32(ray, taking, _mm512_add_epi32(_mm512_set1_epi32(next), lane_order));
    count = _mm512_mask_mov_epi32(count, taking, _mm512_setzero_si512());
    active |= taking;
    next += _mm_popcnt_u32(taking);
  };
  take_rays(0xffff);

  const __m512i max_count = _mm512_set1_epi32(max_samples), one = _mm512_set1_epi32(1);
  while (active) {
    const __m512 param = _mm512_fmadd_ps(_mm512_cvtepi32_ps(index), f[LaneInputs::kStep], f[LaneInputs::kFirst]);
    // Done: full, past the lattice's end, or past the straight part (left to MarchSegment).
    const __mmask16 full = _mm512_mask_cmpge_epi32_mask(active, count, max_count);
    const __mmask16 before_end = _mm512_cmp_ps_mask(param, f[LaneInputs::kEnd], _CMP_LT_OQ);
    const __mmask16 beyond = _mm512_mask_cmp_ps_mask(active & ~full & before_end, param, f[LaneInputs::kStraightEnd],
                                                     _CMP_GT_OQ);
    const __mmask16 done = full | (active & ~before_end) | beyond;
    if (done) {
      alignas(64) int done_ray[16];
      _mm512_store_si512(done_ray, ray);
      for (__mmask16 m = beyond; m; m &= m - 1) beyond_straight[done_ray[__builtin_ctz(m)]] = 1;
      _mm512_mask_i32scatter_epi32(counts, done, ray, count, 4);
      const __m512i slot = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), done, ray, slots, 4);
      _mm512_mask_i32scatter_epi32(indices, done, slot, index, 4);
      active &= ~done;
      take_rays(done);
      continue;
    }
    __m512i cell[3];
    const __mmask16 inside = LatticePointCells(f, param, box, res, active, cell);
    const __m512i size = EmptyBlockSizes(tables, cell[0], cell[1], cell[2], inside);
    const __mmask16 occupied = _mm512_mask_cmpeq_epi32_mask(inside, size, _mm512_setzero_si512());
    const __mmask16 empty = inside & ~occupied;
    // Kept: written to the ray's row; the lane moves on by one point, as outside the grid.
    if (params_out) {
      const __m512i row = _mm512_add_epi32(_mm512_mullo_epi32(ray, max_count), count);
      _mm512_mask_i32scatter_ps(params_out, occupied, row, param, 4);
    }
    count = _mm512_mask_add_epi32(count, occupied, count, one);
    index = _mm512_mask_add_epi32(index, active & ~empty, index, one);
    if (!empty) continue;
    // Empty: to the first lattice point past the block's exit.
    const __m512i jump = PointsToBlockExit(f, cell, size, param);
    index = _mm512_mask_add_epi32(index, empty, index, jump);
  }
  // Contracted spaces: the points beyond the unit cube, one ray at a time.
  for (int a = 0; a < n; ++a) {
    if (!beyond_straight[a]) continue;
    const int k = slots[a];
    counts[a] += MarchSegment(rays[k], lattices[k], &indices[k], box, grid, max_samples - counts[a],
                              params_out ? params_out + static_cast<size_t>(a) * max_samples + counts[a] : nullptr);
  }
#endif  // __AVX512F__
}

}  // namespace nerf
