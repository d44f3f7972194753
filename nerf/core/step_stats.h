// What one training step reports, for every model, and the check that stops a step whose loss or
// gradients are not finite.
#ifndef NERF_CORE_STEP_STATS_H_
#define NERF_CORE_STEP_STATS_H_

#include <cstddef>
#include <limits>
#include <string>

namespace nerf {

struct StepStats {
  double loss = 0;  // the step's photometric loss (seed model: coarse + fine MSE)
  double psnr = 0;  // of the rendered colour (seed model: the fine, else the coarse)
  double learning_rate = 0;
  // Models that refine cameras: the mean angle of their rotation corrections, in degrees, so that
  // progress shows whether the poses still move; NaN otherwise.
  double camera_correction_deg = std::numeric_limits<double>::quiet_NaN();
  // What the step changed that the user should hear of (a restarted field), or empty.
  std::string event;
  // The field started over after this step: what it had learned, and the held-out curve so far, no
  // longer describe the model.
  bool field_restarted = false;
  // Where the step met a value that is not finite ("loss", "gradients"); empty if none. The step
  // then leaves the parameters as they were.
  std::string non_finite;
};

// "loss" if the loss is not finite, else "gradients" if one of the n gradients is not, else "".
std::string NonFiniteStage(double loss, const float* grads, size_t n);

}  // namespace nerf

#endif  // NERF_CORE_STEP_STATS_H_
