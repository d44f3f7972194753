// The hash encoding alone (nerf/encodings/hash_grid.h), threaded as the fast model's training step
// threads it: the forward over chunks of 4096 samples shared between the threads, the backward
// (the scatter) each thread over its own levels. The samples lie along random rays through a ball
// in the unit cube, 40 per ray at lego's marching step, so that consecutive samples share cells on
// the coarse levels as a ray's samples do in training. Also the cost of the 8-lane gather
// instruction against eight 64-bit loads put together, from a table that fits the first-level
// cache: CPUs with the gather-data-sampling fix (Intel up to Ice Lake) take several times longer
// for the gather. Usage: hash_grid_bench [log2_table_size] [rounds]
#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "nerf/encodings/hash_grid.h"
#include "nerf/encodings/table_pair_loads.h"

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

constexpr size_t kSamples = 140000;  // about a lego training step's encoded samples
constexpr size_t kChunk = 4096;      // FastModel's kGridChunkSamples
constexpr int kRaySamples = 40;

std::vector<float> RayPositions(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0, 1);
  std::vector<float> positions(3 * n);
  const float step = 1.7f / 1024;  // lego: the box's diagonal over marching_steps 1024
  for (size_t s = 0; s < n;) {
    float direction[3], end[3], direction_norm = 0, end_norm = 0;
    for (int k = 0; k < 3; ++k) {
      direction[k] = normal(rng), end[k] = normal(rng);
      direction_norm += direction[k] * direction[k], end_norm += end[k] * end[k];
    }
    for (int k = 0; k < 3; ++k) end[k] = 0.5f + 0.3f * end[k] / std::sqrt(end_norm);
    for (int j = 0; j < kRaySamples && s < n; ++j, ++s) {
      for (int k = 0; k < 3; ++k) {
        positions[3 * s + k] = end[k] + direction[k] / std::sqrt(direction_norm) * step * (j - kRaySamples);
      }
    }
  }
  return positions;
}

#ifdef __AVX512F__
// Nanoseconds per 8 entries (8 bytes each) from a 32 KiB table: with the gather instruction, and
// with eight 64-bit loads put together (what HashGrid::GatherPairs does).
void GatherInstructionProbe() {
  std::vector<float> table(8192);
  std::vector<uint32_t> index(8 * 1024);
  std::mt19937 rng(1);
  for (float& v : table) v = static_cast<float>(rng() % 1000) * 1e-3f;
  for (uint32_t& i : index) i = (rng() % 4096) * 2;
  const int rounds = 20000;
  auto time = [&](auto load) {
    __m512 sum = _mm512_setzero_ps();
    const double start = Now();
    for (int round = 0; round < rounds; ++round) {
      for (size_t k = 0; k < index.size(); k += 8) sum = _mm512_add_ps(sum, load(&index[k]));
    }
    const double ns = (Now() - start) / (rounds * (index.size() / 8.0)) * 1e9;
    return ns + 0.0f * _mm512_reduce_add_ps(sum);
  };
  const double gather = time([&](const uint32_t* at) {
    const __m512i at64 = _mm512_cvtepu32_epi64(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(at)));
    return _mm512_castpd_ps(_mm512_i64gather_pd(at64, table.data(), sizeof(float)));
  });
  const double loads = time([&](const uint32_t* at) { return nerf::LoadTablePairs(table.data(), at); });
  std::printf("8 entries of 8 bytes, cache-resident, one thread: gather instruction %.2f ns, 64-bit loads %.2f ns\n",
              gather, loads);
}
#endif

}  // namespace

int main(int argc, char** argv) {
  nerf::HashGridConfig config;
  if (argc > 1) config.log2_table_size = std::atoi(argv[1]);
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 10;
  const nerf::HashGrid grid(config);
  std::vector<float> params(grid.n_params()), grads(grid.n_params());
  grid.Initialize(1, params.data());
  const std::vector<float> positions = RayPositions(kSamples, 3);
  const int dims = config.output_dims();
  std::vector<float> features(dims * kSamples), d_features(dims * kSamples);
  std::mt19937 rng(4);
  std::normal_distribution<float> normal(0, 1e-3f);
  for (float& v : d_features) v = normal(rng);

  double forward = 1e30, backward = 1e30;
  std::vector<double> thread_backward(omp_get_max_threads(), 0.0);  // of the best round
  for (int round = 0; round < rounds; ++round) {
    const double start = Now();
#pragma omp parallel for schedule(dynamic)
    for (size_t first = 0; first < kSamples; first += kChunk) {
      grid.Forward(params.data(), &positions[3 * first], std::min(kChunk, kSamples - first), &features[dims * first]);
    }
    const double middle = Now();
    std::vector<double> thread_seconds(thread_backward.size(), 0.0);
#pragma omp parallel
    {
      const int thread = omp_get_thread_num(), n_threads = omp_get_num_threads();
      for (size_t first = 0; first < kSamples; first += kChunk) {
        grid.Backward(&positions[3 * first], std::min(kChunk, kSamples - first), &d_features[dims * first],
                      grads.data(), thread, n_threads);
      }
      thread_seconds[thread] = Now() - middle;
    }
    const double backward_seconds = Now() - middle;
    forward = std::min(forward, middle - start);
    if (backward_seconds < backward) {
      backward = backward_seconds;
      thread_backward = thread_seconds;
    }
  }
  const double lookups = static_cast<double>(kSamples) * config.levels;
  std::printf("%zu samples on rays, %d levels, tables of 2^%d entries (%.0f MiB), %d threads, best of %d rounds:\n",
              kSamples, config.levels, config.log2_table_size, grid.n_params() * 4.0 / (1 << 20), omp_get_max_threads(),
              rounds);
  std::printf("  forward  %.2f ms, %.1f ns per sample and level\n", forward * 1e3, forward / lookups * 1e9);
  std::printf("  backward %.2f ms, %.1f ns per sample and level; each thread's own levels took", backward * 1e3,
              backward / lookups * 1e9);
  for (double seconds : thread_backward) std::printf(" %.2f", seconds * 1e3);
  std::printf(" ms\n");
#ifdef __AVX512F__
  GatherInstructionProbe();
#endif
  return 0;
}
