// Counter-based random numbers: a stream is keyed by (seed, stream id), so every ray draws the same
// numbers whichever thread renders it and in whatever order. SplitMix64 (Steele et al. 2014).
#ifndef NERF_CORE_RANDOM_H_
#define NERF_CORE_RANDOM_H_

#include <cstdint>

namespace nerf {

class RandomStream {
 public:
  RandomStream(uint64_t seed, uint64_t stream)
      : state_(Mix(seed * 0x9E3779B97F4A7C15ull + Mix(stream + 0x632BE59BD9B4E019ull))) {}

  uint64_t NextU64() { return Mix(state_ += 0x9E3779B97F4A7C15ull); }
  // Uniform in [0, 1).
  double Uniform() { return (NextU64() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n).
  uint64_t Below(uint64_t n) { return static_cast<uint64_t>(Uniform() * n) % n; }
  // Standard normal (Box-Muller).
  double Normal();

 private:
  static uint64_t Mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t state_;
};

inline double RandomStream::Normal() {
  const double u1 = 1.0 - Uniform();  // (0, 1]
  const double u2 = Uniform();
  return __builtin_sqrt(-2.0 * __builtin_log(u1)) * __builtin_cos(6.283185307179586 * u2);
}

}  // namespace nerf

#endif  // NERF_CORE_RANDOM_H_
