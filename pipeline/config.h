// The effective configuration of a training run: every option (the registry of nerf/core/options.h),
// JSON in and out (unknown keys and out-of-range values rejected), saved next to each checkpoint
// with the presets that set some of its values.
#ifndef PIPELINE_CONFIG_H_
#define PIPELINE_CONFIG_H_

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "datasets/scene_loader.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/core/options.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/seed/nerf_renderer.h"
#include "nerf/models/seed/trainer.h"

namespace nerf {

// A rule about the scene or the command that set some options, rather than the defaults, the config
// file or the flags; recorded in config.json with its reason.
struct AppliedPreset {
  std::string name;
  std::string reason;
  nlohmann::json values;  // the options it set, in config.json's layout
};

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
  // Budget: at most one of minutes and steps is > 0; with neither, the command's budget preset.
  double minutes = 0;   // wall clock from process start, loading included
  int64_t steps = 0;
  // Training ends before the budget once the held-out estimate has stopped rising
  // (pipeline/flat_curve_rule.h): the best estimate of the last stop_when_flat_minutes under
  // stop_when_flat_db above the best before them. 0: train to the budget.
  double stop_when_flat_minutes = 0;
  double stop_when_flat_db = 0.05;
  // Reporting.
  double eval_every_seconds = 60;  // held-out estimate into report/metrics.csv (pipeline/heldout_eval.h)
  int eval_views = 0;              // held-out views evaluated during training and at its end; 0: all
  double checkpoint_every_seconds = 300;
  uint64_t seed = 0;
  // Models.
  FastModelConfig fast;
  NerfModelConfig nerf;
  TrainOptions nerf_train;
  // Not options: what set some of the values above (BuildConfig in pipeline/train_command.cc).
  std::vector<AppliedPreset> presets;

  void Check() const;  // throws InputError naming the option
};

// Every option of a run, its key, range and help stated once (nerf/core/options.h); the models'
// options come from their own structs' VisitOptions.
template <typename V>
void VisitOptions(V& v, PipelineConfig* c) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::vector<std::string> toggle = {"auto", "on", "off"};
  v.Choice("model", &c->model, {"fast", "nerf"}, "fast (hash grid) or nerf (the paper's MLP)");
  v.Number("llff_downsample", &c->llff_downsample, 0, 64,
           "LLFF: read images_N (0: the largest N that keeps images within 0.6 megapixels)");
  v.Flag("blender_half_res", &c->blender_half_res, "Blender: train and evaluate at half resolution");
  v.Number("blender_test_skip", &c->blender_test_skip, 1, 1000, "Blender: use every Nth held-out view");
  v.Choice("ndc", &c->ndc, toggle, "NDC rays (auto: forward-facing scenes)");
  v.Choice("white_background", &c->white_background, toggle, "white background (auto: RGBA images)");
  v.Choice("contract", &c->contract, toggle, "contracted unbounded space (auto: 360 captures of opaque photos)");
  v.Number("bd_factor", &c->bd_factor, 1e-3, 100, "LLFF: scale the scene so that the nearest bound is 1 / bd_factor");
  v.Number("minutes", &c->minutes, 0, 1e6,
           "wall-clock budget in minutes from process start, loading included (with neither minutes nor "
           "steps: the command's budget preset)");
  v.Number("steps", &c->steps, 0, 1e9, "training steps instead of a time budget (0: use minutes)");
  v.Number("stop_when_flat_minutes", &c->stop_when_flat_minutes, 0, 1e6,
           "end training once the held-out estimate's best of this many minutes is under stop_when_flat_db above "
           "the best before them (0: train to the budget)");
  v.Number("stop_when_flat_db", &c->stop_when_flat_db, 0, 100,
           "the least gain in dB over stop_when_flat_minutes that keeps training going");
  v.Number("eval_every_seconds", &c->eval_every_seconds, 1, kInf, "seconds between held-out estimates in training");
  v.Number("eval_views", &c->eval_views, 0, 10000, "held-out views evaluated in training and at its end (0: all)");
  v.Number("checkpoint_every_seconds", &c->checkpoint_every_seconds, 1, kInf, "seconds between OUT/last.ckpt saves");
  v.Number("seed", &c->seed, 0, 1e18, "random seed of initialisation and ray sampling");
  v.Object("fast", [&](auto& fast) { VisitOptions(fast, &c->fast); });
  v.Object("nerf", [&](auto& nerf) {
    VisitOptions(nerf, &c->nerf);
    VisitOptions(nerf, &c->nerf_train);
  });
}

// Every option with its default, for `nerf options`, the flags and docs/OPTIONS.md's table.
std::vector<OptionInfo> ListConfigOptions();
// docs/OPTIONS.md's option table (`nerf options --markdown`), with the presets that set each option.
std::string OptionTableMarkdown();
// `text` as a markdown table cell ('|' escaped).
std::string MarkdownCell(std::string text);

// Reads a JSON object (a --config file or a checkpoint's config) over `config`: keys not given keep
// their values; a "presets" record is read back as such. Throws InputError naming `source` and the
// key for unknown keys or bad values.
void ApplyConfigJson(const nlohmann::json& json, const std::string& source, PipelineConfig* config);
nlohmann::json ConfigToJson(const PipelineConfig& config);
// A config file's text: JSON that ApplyConfigJson takes; InputError naming `source` otherwise.
void ApplyConfigText(const std::string& text, const std::string& source, PipelineConfig* config);

// The option `key` (a full path: fast.grid.levels) or InputError.
const OptionInfo& FindOption(const std::vector<OptionInfo>& options, const std::string& key);
// Sets option `key` from its text on the command line; errors start with `source` (the flag).
void ApplyOptionText(const std::string& key, const std::string& text, const std::string& source,
                     PipelineConfig* config);

}  // namespace nerf

#endif  // PIPELINE_CONFIG_H_
