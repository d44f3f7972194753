// Presets: values a new run takes from what its scene is, rather than from the defaults, the config
// file or the flags. Each is keyed by what the scene setup decided (nerf/cameras/scene_setup.h): the
// ray space (NDC, box or contracted) and the kind of data (a synthetic object on a transparent
// background, or photos). BuildConfig (pipeline/train_command.cc) applies them once, after the
// setup has decided and before the config file and the flags, which override them; config.json,
// the setup table and `nerf options` say which preset set each value, and why.
//
// The options' defaults (nerf/models/fast/fast_model_config.h) are those of a box scene; a preset
// holds what another kind of scene trains better with, each value measured on that kind of scene
// (docs/EVIDENCE.md).
#ifndef PIPELINE_PRESETS_H_
#define PIPELINE_PRESETS_H_

#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"
#include "pipeline/config.h"

namespace nerf {

struct ScenePreset {
  std::string name;
  std::string model;  // the model whose options it sets: fast or nerf
  std::string when;   // the scenes it applies to, in words ("NDC scenes")
  std::string reason;
  nlohmann::json values;  // in config.json's layout
  bool (*applies)(const PreparedScene& scene);
};

// Every preset, in the order they apply (a later one wins where two set one key).
const std::vector<ScenePreset>& ScenePresetTable();

// The presets for `scene` and `model`, in the order they apply.
std::vector<AppliedPreset> ScenePresets(const PreparedScene& scene, const std::string& model);

// The command that trains: its presets differ (nerf run's budgets and stopping rule).
enum class TrainingCommand { kTrain, kRun };

// A budget preset of `minutes`, and why.
AppliedPreset BudgetPreset(double minutes, const std::string& why);
// The budget a new run gets when neither the config file nor the flags set minutes or steps:
// nerf train's 10 minutes; nerf run's RunBudgetMinutes of the scene's kind, and for a forward-facing
// scene with the fast model its learning rate annealed over that budget in place of the NDC
// preset's step decay. Applied before the config file and the flags, which override its values.
AppliedPreset BudgetPreset(TrainingCommand command, const PreparedScene& scene, const std::string& model);
// nerf run's training minutes when --minutes and --steps are not given.
double RunBudgetMinutes(SceneKind kind);
// The command's own presets, applied after the scene's and before the config file and the flags:
// nerf run's RunStopPreset; none for nerf train.
std::vector<AppliedPreset> CommandPresets(TrainingCommand command);

// nerf run's rule for ending training (stop_when_flat_minutes 1): training ends once the held-out
// estimate of the last minute is under stop_when_flat_db above the best before it, and the budget
// is only its cap. Applied before the config file and the flags, so `--stop-when-flat 0` trains to
// the budget.
AppliedPreset RunStopPreset();

// Sets the preset's values in `config` (through ApplyConfigJson) and records it.
void ApplyPreset(const AppliedPreset& preset, PipelineConfig* config);

// The presets that set option `key` (fast.grid.finest_resolution), as
// "fast ndc (forward-facing scenes in NDC space): 1024"; the scenes' and nerf run's.
std::vector<std::string> PresetsSetting(const std::string& key);

// A preset's values as "fast.batch_samples=65536, fast.lrate_decay=10".
std::string PresetValuesText(const nlohmann::json& values);

}  // namespace nerf

#endif  // PIPELINE_PRESETS_H_
