#include "bench/roofline.h"

#include <omp.h>

#include <Eigen/Dense>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "nerf/networks/dense_kernels.h"
#include "util/error.h"

#if defined(__AMX_TILE__) && defined(__AMX_BF16__)
#include <immintrin.h>
#endif

namespace nerf {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kProbeSeconds = 0.4;

double SecondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Runs `work(thread, n_threads, round)` on every thread, round after round, until kProbeSeconds
// have passed; returns the units done per second (each call returns the units it did).
template <typename Work>
double RatePerSecond(Work&& work) {
  work(0, 1, 0);  // touch the pages and warm the caches once
  double units = 0;
  const auto start = Clock::now();
  for (uint64_t round = 1; SecondsSince(start) < kProbeSeconds; ++round) {
#pragma omp parallel reduction(+ : units)
    units += work(omp_get_thread_num(), omp_get_num_threads(), round);
  }
  return units / SecondsSince(start);
}

// A cheap stream of well-mixed 64-bit numbers (splitmix64).
inline uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

std::vector<std::pair<int, int>> LayerShapes(const std::vector<int>& widths) {
  std::vector<std::pair<int, int>> out;
  for (size_t l = 0; l + 1 < widths.size(); ++l) out.emplace_back(widths[l], widths[l + 1]);
  return out;
}

double DenseForwardFlops(const std::vector<std::pair<int, int>>& layers_in_out) {
  double flops = 0;
  for (const auto& [in, out] : layers_in_out) flops += 2.0 * in * out;
  return flops;
}

double GemmProbeGflops(const std::vector<std::pair<int, int>>& layers_in_out, int batch) {
  Eigen::setNbThreads(1);  // one product per thread, as the stages run
  const int n_threads = omp_get_max_threads();
  std::vector<std::vector<Eigen::MatrixXf>> weights(n_threads), inputs(n_threads), outputs(n_threads);
  for (int t = 0; t < n_threads; ++t) {
    for (const auto& [in, out] : layers_in_out) {
      weights[t].push_back(Eigen::MatrixXf::Random(out, in));
      inputs[t].push_back(Eigen::MatrixXf::Random(in, batch));
      outputs[t].push_back(Eigen::MatrixXf::Zero(out, batch));
    }
  }
  const double flops = DenseForwardFlops(layers_in_out) * batch;
  return RatePerSecond([&](int t, int, uint64_t) {
           for (size_t l = 0; l < layers_in_out.size(); ++l) {
             outputs[t][l].noalias() = weights[t][l] * inputs[t][l];
           }
           return flops;
         }) /
         1e9;
}

double AmxTilePeakGflops() {
#if defined(__AMX_TILE__) && defined(__AMX_BF16__)
  if (ActiveDenseBf16Backend() != DenseBf16Backend::kAmx) return 0;  // also asks the kernel for the tiles
  constexpr int kProducts = 4096;
  return RatePerSecond([](int, int, uint64_t) {
           struct alignas(64) {
             uint8_t palette_id = 1, start_row = 0, reserved[14] = {};
             uint16_t colsb[16] = {};
             uint8_t rows[16] = {};
           } config;
           for (int t = 0; t < 8; ++t) {
             config.colsb[t] = 64;
             config.rows[t] = 16;
           }
           _tile_loadconfig(&config);
           alignas(64) static const uint16_t ones[512] = {0x3f80};  // bf16 1.0, then zeros
           _tile_loadd(4, ones, 64);
           _tile_loadd(6, ones, 64);
           _tile_zero(0);
           _tile_zero(1);
           _tile_zero(2);
           _tile_zero(3);
           for (int i = 0; i < kProducts / 4; ++i) {
             _tile_dpbf16ps(0, 4, 6);
             _tile_dpbf16ps(1, 4, 6);
             _tile_dpbf16ps(2, 4, 6);
             _tile_dpbf16ps(3, 4, 6);
           }
           _tile_release();
           return kProducts * 2.0 * 16 * 16 * 32;
         }) /
         1e9;
#else
  return 0;
#endif
}

DenseLimit DenseProductLimit(const std::vector<std::pair<int, int>>& layers_in_out, bool bf16) {
  if (bf16 && ActiveDenseBf16Backend() == DenseBf16Backend::kAmx) {
    return {AmxTilePeakGflops(), "AMX bf16 tile peak (TDPBF16PS, operands in tiles)"};
  }
  return {GemmProbeGflops(layers_in_out, 4096), "Eigen fp32 GEMM, same shapes"};
}

// 2^20 random entries in [first, first + count) for each thread, drawn before timing: the probes
// read them in order, so that their loads are independent of each other as the hash grid's are
// (a generator or a division in the loop would bound it instead of the memory).
std::vector<std::vector<uint32_t>> RandomEntries(size_t entries, bool split_by_thread) {
  const int n_threads = omp_get_max_threads();
  std::vector<std::vector<uint32_t>> out(n_threads, std::vector<uint32_t>(1 << 20));
  for (int t = 0; t < n_threads; ++t) {
    const size_t count = split_by_thread ? entries / n_threads : entries, first = split_by_thread ? count * t : 0;
    uint64_t key = Mix(t + 1);
    for (uint32_t& e : out[t]) e = static_cast<uint32_t>(first + (key = Mix(key)) % count);
  }
  return out;
}

double GatherProbeRate(size_t bytes) {
  const size_t entries = bytes / 8;
  std::vector<float> table(2 * entries, 1.0f);
  const std::vector<std::vector<uint32_t>> picks = RandomEntries(entries, false);
  std::vector<float> sink(64 * omp_get_max_threads());
  return RatePerSecond([&](int t, int, uint64_t) {
    const std::vector<uint32_t>& at = picks[t];
    float a = 0, b = 0, c = 0, d = 0;
    for (size_t k = 0; k + 1 < at.size(); k += 2) {
      a += table[2 * size_t{at[k]}];
      b += table[2 * size_t{at[k]} + 1];
      c += table[2 * size_t{at[k + 1]}];
      d += table[2 * size_t{at[k + 1]} + 1];
    }
    sink[64 * t] += a + b + c + d;
    return static_cast<double>(at.size());
  });
}

double ScatterProbeRate(size_t bytes) {
  const size_t entries = bytes / 8;
  std::vector<float> table(2 * entries, 0.0f);
  // Each thread owns a contiguous share of the entries, as each owns its levels in the step.
  const std::vector<std::vector<uint32_t>> picks = RandomEntries(entries, true);
  return RatePerSecond([&](int t, int, uint64_t) {
    for (uint32_t e : picks[t]) {
      table[2 * size_t{e}] += 1e-3f;
      table[2 * size_t{e} + 1] -= 1e-3f;
    }
    return static_cast<double>(picks[t].size());
  });
}

double StreamProbeBytesPerSecond(size_t bytes) {
  const size_t n = bytes / sizeof(float);
  std::vector<float> from(n, 1.0f), to(n, 0.0f);
  return RatePerSecond([&](int t, int n_threads, uint64_t) {
    const size_t share = n / n_threads, first = share * t;
    std::memcpy(to.data() + first, from.data() + first, share * sizeof(float));
    return 2.0 * share * sizeof(float);
  });
}

namespace {

// Three significant digits, without an exponent for rates in the thousands.
std::string ThreeDigits(double x) {
  char out[32];
  std::snprintf(out, sizeof(out), x >= 1000 ? "%.0f" : "%.3g", x);
  return out;
}

}  // namespace

std::string RooflineTable(const std::vector<RooflineRow>& rows) {
  std::string out = "| stage | seconds | work | achieved | limit (probe) | of limit |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const RooflineRow& r : rows) {
    char seconds[32], achieved[64], limit[192], fraction[32];
    std::snprintf(seconds, sizeof(seconds), "%.2f", r.seconds);
    if (r.unit.empty()) {  // a stage with no rate counted
      std::snprintf(achieved, sizeof(achieved), "-");
    } else {
      std::snprintf(achieved, sizeof(achieved), "%s %s", ThreeDigits(r.achieved).c_str(), r.unit.c_str());
    }
    if (r.bound_seconds > 0) {
      std::snprintf(achieved, sizeof(achieved), "-");
      std::snprintf(limit, sizeof(limit), "%.2f s at the probes' rates (%s)", r.bound_seconds, r.limit_name.c_str());
      std::snprintf(fraction, sizeof(fraction), "%.0f %%", 100.0 * r.bound_seconds / r.seconds);
    } else if (r.limit > 0) {
      std::snprintf(limit, sizeof(limit), "%s %s (%s)", ThreeDigits(r.limit).c_str(), r.unit.c_str(),
                    r.limit_name.c_str());
      std::snprintf(fraction, sizeof(fraction), "%.0f %%", 100.0 * r.achieved / r.limit);
    } else {
      std::snprintf(limit, sizeof(limit), "-");
      std::snprintf(fraction, sizeof(fraction), "-");
    }
    out += StrCat("| ", r.stage, " | ", seconds, " | ", r.work, " | ", achieved, " | ", limit, " | ", fraction, " |\n");
  }
  return out;
}

}  // namespace nerf
