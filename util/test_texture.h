// Procedural texture for synthetic test scenes: value noise (a hash of the integer lattice,
// bilinearly interpolated, several octaves), so that rendered views have features to match and
// detail to fit.
#ifndef UTIL_TEST_TEXTURE_H_
#define UTIL_TEST_TEXTURE_H_

#include <cmath>
#include <cstdint>

namespace nerf {

inline double Lattice(int x, int y, int seed) {
  uint32_t h = static_cast<uint32_t>(x) * 374761393u + static_cast<uint32_t>(y) * 668265263u + seed * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  return ((h ^ (h >> 16)) & 0xffff) / 65535.0;
}

// In [0, 1), detail from 1/4 down to 1/64 of a unit of (u, v).
inline double Noise(double u, double v, int seed) {
  double sum = 0, amplitude = 0.5, frequency = 4;
  for (int octave = 0; octave < 5; ++octave) {
    const double x = u * frequency, y = v * frequency;
    const int xi = static_cast<int>(std::floor(x)), yi = static_cast<int>(std::floor(y));
    const double fx = x - xi, fy = y - yi;
    const double a = Lattice(xi, yi, seed + octave), b = Lattice(xi + 1, yi, seed + octave);
    const double c = Lattice(xi, yi + 1, seed + octave), d = Lattice(xi + 1, yi + 1, seed + octave);
    sum += amplitude * ((a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy);
    amplitude *= 0.5;
    frequency *= 2;
  }
  return sum;
}

}  // namespace nerf

#endif  // UTIL_TEST_TEXTURE_H_
