#include "pipeline/presets.h"

#include "util/error.h"

namespace nerf {
using json = nlohmann::json;

namespace {

bool InNdc(const PreparedScene& scene) { return scene.space.ndc; }
bool InContractedSpace(const PreparedScene& scene) { return scene.space.contracted; }
bool Synthetic(const PreparedScene& scene) { return scene.kind == SceneKind::kSynthetic; }
bool NotSynthetic(const PreparedScene& scene) { return scene.kind != SceneKind::kSynthetic; }

// "fast.grid.levels" -> value for every leaf of `values`.
void Flatten(const json& values, const std::string& path, std::vector<std::pair<std::string, json>>* out) {
  if (!values.is_object()) {
    out->emplace_back(path, values);
    return;
  }
  for (const auto& [key, value] : values.items()) Flatten(value, path.empty() ? key : path + "." + key, out);
}

std::vector<ScenePreset> MakeTable() {
  std::vector<ScenePreset> table;
  // Forward-facing captures in NDC space: few views of one side of a scene, which the field
  // overfits (its held-out PSNR flat from a third of the budget while the training PSNR climbs).
  // Each value was chosen on fern at 15 minutes (docs/EVIDENCE.md): 2^16 samples per step scored
  // above 2^17 and far above 2^18; the learning rate falling 10x per 10k steps reaches the plateau
  // of 15k's best runs ~3 minutes sooner, 20k peaks at 9 minutes and falls after (annealed over 15
  // minutes to 0.018x instead: 0.14 dB lower); the distortion loss at 0.01 against 0.003-0.005, which score as high but render 30 % slower; the hash tables'
  // weight decay 0.07 led 0.01-0.1; the finest level 1024 (NDC's x and y span the image, so ~1.4
  // cells per pixel of a 504-pixel-wide capture) led 2048, whose finer levels fit what the views
  // leave free.
  table.push_back({"fast ndc",
                   "fast",
                   "forward-facing scenes in NDC space",
                   "a forward-facing capture in NDC space: more, smaller steps, a learning rate that settles before "
                   "the field overfits its few views, the distortion loss, weight decay on the hash entries few "
                   "rays constrain, and a finest level near the image's pixels",
                   {{"fast",
                     {{"batch_samples", 1 << 16},
                      {"lrate_decay", 10},
                      {"distortion_weight", 0.01},
                      {"hash_l2", 0.07},
                      {"grid", {{"finest_resolution", 1024}}}}}},
                   InNdc});
  // 360 captures in the contracted space: their held-out PSNR still climbs at the end of a budget,
  // where a step decay has slowed the field, so only the budget's anneal (0.3 led 0.1 on bonsai);
  // fog in the room around the subject costs samples on every ray, which a strong distortion loss
  // clears (docs/EVIDENCE.md).
  table.push_back({"fast contracted",
                   "fast",
                   "360 scenes in the contracted space",
                   "a 360 capture in the contracted space: no step decay, the learning rate annealed to 0.3x over "
                   "the budget, and a strong distortion loss that clears the fog around the subject",
                   {{"fast", {{"lrate_decay", 0}, {"budget_decay", 0.3}, {"distortion_weight", 0.2}}}},
                   InContractedSpace});
  // Lego, 30 minutes: at the defaults (2^19 entries, one colour layer) the held-out and the training
  // PSNR are both flat from minute 14, a field out of capacity; 2^20 entries with two colour layers
  // ended higher, 2^21 no higher. With that field, nerfacc's instant-ngp schedule (held for half the
  // budget, then three drops of 0.33x) ended above the step decay. The larger field was behind on
  // bonsai and not measured on fern, so photos keep the defaults (docs/EVIDENCE.md).
  table.push_back({"fast blender",
                   "fast",
                   "synthetic objects (Blender scenes)",
                   "a synthetic object: a larger hash table and a second colour layer, which its many views fill "
                   "where the defaults go flat, and the learning rate held until half the budget, then 0.33x at "
                   "1/2, 3/4 and 9/10 of it",
                   {{"fast",
                     {{"grid", {{"log2_table_size", 20}}},
                      {"colour_hidden_layers", 2},
                      {"lrate_decay", 0},
                      {"budget_decay", 0.036},
                      {"budget_decay_shape", "steps"}}}},
                   Synthetic});
  // configs/lego.txt and configs/fern.txt of nerf-pytorch: shared values, then the differences.
  const json shared = {{"N_samples", 64}, {"use_viewdirs", true}, {"N_rand", 1024}, {"precrop_frac", 0.5}};
  json lego = shared, fern = shared;
  lego.update({{"N_importance", 128},
               {"raw_noise_std", 0.0},
               {"lrate_decay", 500},
               {"no_batching", true},
               {"precrop_iters", 500}});
  fern.update({{"N_importance", 64},
               {"raw_noise_std", 1.0},
               {"lrate_decay", 250},
               {"no_batching", false},
               {"precrop_iters", 0}});
  table.push_back({"nerf-pytorch lego",
                   "nerf",
                   "synthetic objects (Blender scenes)",
                   "the seed model on a synthetic object trains with nerf-pytorch's settings for its synthetic scenes",
                   {{"nerf", lego}},
                   Synthetic});
  table.push_back({"nerf-pytorch fern",
                   "nerf",
                   "photos (LLFF scenes)",
                   "the seed model on photos trains with nerf-pytorch's settings for its forward-facing scenes",
                   {{"nerf", fern}},
                   NotSynthetic});
  return table;
}

}  // namespace

const std::vector<ScenePreset>& ScenePresetTable() {
  static const std::vector<ScenePreset> table = MakeTable();
  return table;
}

std::vector<AppliedPreset> ScenePresets(const PreparedScene& scene, const std::string& model) {
  std::vector<AppliedPreset> out;
  for (const ScenePreset& preset : ScenePresetTable()) {
    if (preset.model == model && preset.applies(scene)) out.push_back({preset.name, preset.reason, preset.values});
  }
  return out;
}

AppliedPreset BudgetPreset(double default_minutes, const std::string& why) {
  return {"budget", StrCat("neither minutes nor steps was given: ", why), {{"minutes", default_minutes}}};
}

double RunBudgetMinutes(SceneKind kind) {
  // A forward-facing scene, its learning rate annealed over the budget: in 4.5 minutes the Quick
  // start's held-out PSNR of 7 minutes with the step decay (poses ~0.4 min, video and export
  // ~1 min: under 6 minutes in all). Synthetic scenes: 7 minutes. A 360 capture's field holds the
  // whole room around the subject: 10 minutes (bonsai, 252 photos: poses ~4 min, video ~3.5 min,
  // within 20).
  if (kind == SceneKind::kForwardFacing) return 4.5;
  return kind == SceneKind::k360 ? 10 : 7;
}

AppliedPreset BudgetPreset(TrainingCommand command, const PreparedScene& scene, const std::string& model) {
  if (command == TrainingCommand::kTrain) return BudgetPreset(10, "nerf train's default");
  AppliedPreset preset = BudgetPreset(RunBudgetMinutes(scene.kind),
                                      StrCat("nerf run's default for a ", SceneKindName(scene.kind), " scene"));
  if (scene.space.ndc && model == "fast") {
    // The NDC preset's step decay (10x per 10k steps) is at 0.08x by minute 4.5 on this machine, and
    // the Quick start's held-out PSNR 0.2 dB short of its 7-minute figure; annealed to 0.018x over
    // the short budget it reaches it. Over 15 minutes the step decay led (docs/EVIDENCE.md).
    preset.values["fast"] = {{"lrate_decay", 0}, {"budget_decay", 0.018}};
    preset.reason += ", its learning rate annealed to 0.018x over that short budget in place of the step decay";
  }
  return preset;
}

std::vector<AppliedPreset> CommandPresets(TrainingCommand command) {
  if (command == TrainingCommand::kRun) return {RunStopPreset()};
  return {};
}

AppliedPreset RunStopPreset() {
  // A window of 1 minute ended fern's 15-minute curve at minute 7 with its final PSNR (0.01 dB
  // below), and none of the Quick start's 7-minute, lego's 10-minute or bonsai's curves, which still
  // rise (docs/EVIDENCE.md).
  return {"nerf run",
          "nerf run ends training once the held-out estimate has stopped rising; the budget is its cap",
          {{"stop_when_flat_minutes", 1}}};
}

void ApplyPreset(const AppliedPreset& preset, PipelineConfig* config) {
  ApplyConfigJson(preset.values, "preset " + preset.name, config);
  config->presets.push_back(preset);
}

std::vector<std::string> PresetsSetting(const std::string& key) {
  std::vector<std::string> out;
  for (const ScenePreset& preset : ScenePresetTable()) {
    std::vector<std::pair<std::string, json>> values;
    Flatten(preset.values, "", &values);
    for (const auto& [path, value] : values) {
      if (path == key) out.push_back(StrCat(preset.name, " (", preset.when, "): ", value.dump()));
    }
  }
  for (const AppliedPreset& preset : CommandPresets(TrainingCommand::kRun)) {
    std::vector<std::pair<std::string, json>> values;
    Flatten(preset.values, "", &values);
    for (const auto& [path, value] : values) {
      if (path == key) out.push_back(StrCat(preset.name, " (every scene): ", value.dump()));
    }
  }
  return out;
}

std::string PresetValuesText(const json& values) {
  std::vector<std::pair<std::string, json>> flat;
  Flatten(values, "", &flat);
  std::string out;
  for (const auto& [path, value] : flat) out += (out.empty() ? "" : ", ") + path + "=" + value.dump();
  return out;
}

}  // namespace nerf
