#include "nerf/core/step_stats.h"

#include <cmath>

namespace nerf {

std::string NonFiniteStage(double loss, const float* grads, size_t n) {
  if (!std::isfinite(loss)) return "loss";
  // A sum is NaN or infinite exactly when some term is (or the finite terms overflow, which is no
  // better): one pass, no branch per value.
  float sum = 0.0f;
  for (size_t i = 0; i < n; ++i) sum += grads[i] * 0.0f;
  return std::isfinite(sum) ? "" : "gradients";
}

}  // namespace nerf
