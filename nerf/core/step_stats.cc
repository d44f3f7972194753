#include "nerf/core/step_stats.h"

#include <cmath>
#include <cstdint>
#include <cstring>

namespace nerf {

std::string NonFiniteStage(double loss, const float* grads, size_t n) {
  if (!std::isfinite(loss)) return "loss";
  // A float is NaN or infinite exactly when its exponent bits are all set. The test is integer
  // arithmetic, which the compiler vectorises; a float sum would be one serial chain of adds (4 ms
  // a step over lego's feature gradients).
  uint32_t non_finite = 0;
  for (size_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, grads + i, sizeof(bits));
    non_finite |= static_cast<uint32_t>((bits & 0x7F800000u) == 0x7F800000u);
  }
  return non_finite == 0 ? "" : "gradients";
}

}  // namespace nerf
