// The effective configuration of a training run: every option, its commented default, JSON in and
// out (unknown keys and out-of-range values rejected), saved next to each checkpoint.
#ifndef PIPELINE_CONFIG_H_
#define PIPELINE_CONFIG_H_

#include <nlohmann/json.hpp>
#include <string>

#include "nerf/cameras/scene_setup.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/seed/nerf_renderer.h"
#include "nerf/models/seed/trainer.h"

namespace nerf {

struct PipelineConfig {
  std::string model = "fast";  // "fast" (hash grid, default) or "nerf" (the paper's MLP)
  // Data.
  int llff_downsample = 0;     // LLFF image folder images_N; 0: DefaultLlffDownsample (<= 0.6 MP)
  bool blender_half_res = false;
  int blender_test_skip = 1;
  // Scene setup (auto decides from the data; see nerf/cameras/scene_setup.h).
  std::string ndc = "auto";               // auto | on | off
  std::string white_background = "auto";  // auto | on | off
  std::string contract = "auto";          // auto | on | off: contracted unbounded space (360 scenes)
  double bd_factor = 0.75;
  // Budget: exactly one of minutes and steps is > 0.
  double minutes = 0;   // wall clock from process start, loading included
  int64_t steps = 0;
  // Reporting.
  double eval_every_seconds = 60;  // held-out estimate into report/metrics.csv (pipeline/heldout_eval.h)
  int eval_views = 0;              // held-out views evaluated during training and at its end; 0: all
  double checkpoint_every_seconds = 300;
  uint64_t seed = 0;
  // Models.
  FastModelConfig fast;
  NerfModelConfig nerf;
  TrainOptions nerf_train;

  void Check() const;  // throws InputError naming the option
};

// Reads a JSON object (a --config file or a checkpoint's config) over `config`: keys not given keep
// their values. Throws InputError naming `source` and the key for unknown keys or bad values.
void ApplyConfigJson(const nlohmann::json& json, const std::string& source, PipelineConfig* config);
nlohmann::json ConfigToJson(const PipelineConfig& config);
PipelineConfig LoadConfigFile(const std::string& path);

// Defaults of nerf-pytorch's configs for the seed model: LLFF (fern) and Blender (lego).
void ApplySeedModelDefaults(SceneKind kind, PipelineConfig* config);

}  // namespace nerf

#endif  // PIPELINE_CONFIG_H_
