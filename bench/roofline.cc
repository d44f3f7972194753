#include "bench/roofline.h"

#include <omp.h>

#include <Eigen/Dense>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "util/error.h"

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

double GatherProbeRate(size_t bytes) {
  const size_t entries = bytes / 8;
  std::vector<float> table(2 * entries, 1.0f);
  constexpr int kReads = 1 << 20;
  std::vector<float> sink(64 * omp_get_max_threads());
  return RatePerSecond([&](int t, int, uint64_t round) {
    uint64_t key = Mix(round * 977 + t);
    float a = 0, b = 0;
    for (int k = 0; k < kReads; ++k) {
      key = Mix(key);
      const size_t i = 2 * (key % entries);
      a += table[i];
      b += table[i + 1];
    }
    sink[64 * t] += a + b;
    return static_cast<double>(kReads);
  });
}

double ScatterProbeRate(size_t bytes) {
  const size_t entries = bytes / 8;
  std::vector<float> table(2 * entries, 0.0f);
  constexpr int kWrites = 1 << 20;
  return RatePerSecond([&](int t, int n_threads, uint64_t round) {
    // Each thread owns a contiguous share of the entries, as each owns its levels in the step.
    const size_t share = entries / n_threads, first = share * t;
    uint64_t key = Mix(round * 131 + t);
    for (int k = 0; k < kWrites; ++k) {
      key = Mix(key);
      const size_t i = 2 * (first + key % share);
      table[i] += 1e-3f;
      table[i + 1] -= 1e-3f;
    }
    return static_cast<double>(kWrites);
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

std::string RooflineTable(const std::vector<RooflineRow>& rows) {
  std::string out = "| stage | seconds | work | achieved | limit (probe) | of limit |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const RooflineRow& r : rows) {
    char seconds[32], achieved[64], limit[96], fraction[32];
    std::snprintf(seconds, sizeof(seconds), "%.2f", r.seconds);
    std::snprintf(achieved, sizeof(achieved), "%.3g %s", r.achieved, r.unit.c_str());
    if (r.bound_seconds > 0) {
      std::snprintf(achieved, sizeof(achieved), "-");
      std::snprintf(limit, sizeof(limit), "%.2f s at the probes' rates (%s)", r.bound_seconds, r.limit_name.c_str());
      std::snprintf(fraction, sizeof(fraction), "%.0f %%", 100.0 * r.bound_seconds / r.seconds);
    } else if (r.limit > 0) {
      std::snprintf(limit, sizeof(limit), "%.3g %s (%s)", r.limit, r.unit.c_str(), r.limit_name.c_str());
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
