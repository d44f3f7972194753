// A fast model small enough for whole-step gradient checks in double precision (the tests of
// nerf/models/step_gradient_test.cc and nerf/models/fast/camera_gradient_test.cc): 4 hash levels of at most 2^10
// entries, 16-wide MLPs with fp32 products (float and double then differ by rounding only), about
// 4096 samples per step.
#ifndef NERF_MODELS_FAST_TINY_FAST_CONFIG_H_
#define NERF_MODELS_FAST_TINY_FAST_CONFIG_H_

#include "nerf/models/fast/fast_model.h"

namespace nerf {

inline FastModelConfig TinyFastModelConfig() {
  FastModelConfig config;
  config.field.grid.levels = 4;
  config.field.grid.log2_table_size = 10;
  config.field.grid.base_resolution = 4;
  config.field.grid.finest_resolution = 32;
  config.field.density_hidden = 16;
  config.field.density_outputs = 8;
  config.field.colour_hidden = 16;
  config.field.colour_hidden_layers = 1;
  config.field.mlp_precision = "fp32";
  config.batch_samples = 1 << 12;
  config.initial_batch_rays = 256;
  return config;
}

}  // namespace nerf

#endif  // NERF_MODELS_FAST_TINY_FAST_CONFIG_H_
