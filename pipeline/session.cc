#include "pipeline/session.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "nerf/cameras/error_map.h"
#include "nerf/models/fast/fast_model.h"
#include "nerf/models/seed/seed_model.h"
#include "pipeline/presets.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

LoadedScene LoadSceneForTraining(const std::string& data_dir, const PipelineConfig& config, bool load_images) {
  LoadedScene loaded;
  CheckInput(fs::is_directory(data_dir), data_dir, "scene folder not found");
  loaded.data_dir = fs::absolute(data_dir).lexically_normal().string();
  loaded.format = DetectSceneFormat(loaded.data_dir);
  SceneLoadOptions options;
  options.llff.load_images = load_images;
  options.blender.load_images = load_images;
  options.blender.half_res = config.blender_half_res;
  options.blender.test_skip = config.blender_test_skip;
  if (loaded.format == SceneFormat::kLlff) {
    loaded.llff_downsample = config.llff_downsample;
    if (loaded.llff_downsample == 0) loaded.llff_downsample = DefaultLlffDownsample(loaded.data_dir);
    options.llff.downsample = loaded.llff_downsample;
  }
  loaded.scene = LoadScene(loaded.data_dir, options);
  SceneSetupOptions setup;
  setup.ndc = ParseToggle(config.ndc, "ndc");
  setup.white_background = ParseToggle(config.white_background, "white_background");
  setup.contract = ParseToggle(config.contract, "contract");
  setup.bd_factor = config.bd_factor;
  loaded.prepared = PrepareScene(loaded.scene, setup);
  return loaded;
}

std::unique_ptr<TrainableModel> MakeModel(const PipelineConfig& config, const PreparedScene* scene) {
  if (config.model == "fast") return std::make_unique<FastModel>(config.fast, scene);
  NerfModelConfig model = config.nerf;
  model.white_background = scene->white_background;
  model.contract = scene->space.contracted;
  return std::make_unique<SeedNerfModel>(model, config.nerf_train, scene);
}

std::string RaySpaceName(const RaySpace& space) { return space.ndc ? "ndc" : space.contracted ? "contracted" : "box"; }

std::string CheckpointMetadata(const PipelineConfig& config, const LoadedScene& loaded) {
  json meta;
  meta["config"] = ConfigToJson(config);
  meta["data"] = loaded.data_dir;
  meta["format"] = loaded.format == SceneFormat::kLlff ? "llff" : "blender";
  meta["llff_downsample"] = loaded.llff_downsample;
  meta["scene"] = SceneSignature(loaded);
  meta["space"] = RaySpaceName(loaded.prepared.space);
  return meta.dump(2);
}

namespace {

// FNV-1a over the training views' names, intrinsics and poses in the prepared frame (to 1e-6): the
// same for the same scene whatever its held-out views, different for other photos, other cameras
// or another frame.
std::string TrainingCamerasDigest(const PreparedScene& p) {
  uint64_t hash = 1469598103934665603ull;
  auto add = [&hash](const std::string& text) {
    for (unsigned char c : text) hash = (hash ^ c) * 1099511628211ull;
  };
  for (int v : p.ViewsInSplit(Split::kTrain)) {
    const PreparedView& view = p.views[v];
    add(StrCat(view.name, " ", view.camera.width, "x", view.camera.height));
    char number[32];
    for (double x : {view.camera.fx, view.camera.fy, view.camera.cx, view.camera.cy}) {
      std::snprintf(number, sizeof(number), " %.6g", x);
      add(number);
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        std::snprintf(number, sizeof(number), " %.6f", view.world_from_cam(r, c));
        add(number);
      }
    }
  }
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

}  // namespace

// What identifies a scene is its training views; the held-out ones may differ (a Blender scene's
// test split with more views). Checkpoints from before "training_cameras" held "views", the count
// of all views, which is no longer compared.
json SceneSignature(const LoadedScene& loaded) {
  const PreparedScene& p = loaded.prepared;
  return {{"kind", SceneKindName(p.kind)},
          {"format", loaded.format == SceneFormat::kLlff ? "llff" : "blender"},
          {"width", p.views.front().camera.width},
          {"height", p.views.front().camera.height},
          {"training_views", p.ViewsInSplit(Split::kTrain).size()},
          {"training_cameras", TrainingCamerasDigest(p)}};
}

void CheckSceneMatchesCheckpoint(const Checkpoint& checkpoint, const std::string& checkpoint_path,
                                 const LoadedScene& loaded, bool allow_other) {
  const json meta = json::parse(checkpoint.config_json());
  const json now = SceneSignature(loaded);
  std::string differences;
  if (meta.contains("scene")) {
    for (const auto& [key, value] : meta["scene"].items()) {
      if (now.contains(key) && now[key] != value) {
        differences += StrCat("; ", key, ": trained on ", value.dump(), ", this scene has ", now[key].dump());
      }
    }
  } else if (meta.contains("format") && meta["format"] != now["format"]) {  // checkpoints from before the signature
    differences += StrCat("; format: trained on ", meta["format"].dump(), ", this scene is ", now["format"].dump());
  }
  if (differences.empty() || allow_other) return;
  throw InputError(StrCat(checkpoint_path, ": was trained on another scene than ", loaded.data_dir,
                          differences, ". Give --allow-other-scene to use it anyway."));
}

namespace {

// Options that checkpoints of earlier versions hold under another key or type, in today's form.
void UpgradeCheckpointConfig(json* config) {
  if (!config->is_object() || !config->contains("fast")) return;
  json& fast = (*config)["fast"];
  // fast.bf16_mlp (true or false) became fast.mlp_precision (auto, bf16 or fp32).
  if (fast.is_object() && fast.contains("bf16_mlp") && fast["bf16_mlp"].is_boolean()) {
    fast["mlp_precision"] = fast["bf16_mlp"].get<bool>() ? "bf16" : "fp32";
    fast.erase("bf16_mlp");
  }
  // fast.budget_decay was every space's anneal until 360 scenes got fast.budget_decay_360.
  if (fast.is_object() && fast.contains("budget_decay") && !fast.contains("budget_decay_360")) {
    fast["budget_decay_360"] = fast["budget_decay"];
  }
  // Checkpoints from before the hash tables' weight decay trained without it: a resumed run keeps
  // going without.
  if (fast.is_object() && !fast.contains("hash_l2_ndc")) {
    for (const char* key : {"hash_l2", "hash_l2_ndc", "hash_l2_360"}) fast[key] = 0.0;
  }
  // Before fast.finest_resolution_ndc, NDC scenes' grids had fast.grid.finest_resolution: 0 keeps
  // that grid (and its parameter count).
  if (fast.is_object() && !fast.contains("finest_resolution_ndc")) fast["finest_resolution_ndc"] = 0.0;
  // Before fast.lrate_decay_ndc, NDC scenes decayed on fast.lrate_decay.
  if (fast.is_object() && !fast.contains("lrate_decay_ndc") && fast.contains("lrate_decay")) {
    fast["lrate_decay_ndc"] = fast["lrate_decay"];
  }
  // Before fast.batch_samples_ndc, fast.batch_samples was every space's.
  if (fast.is_object() && !fast.contains("batch_samples_ndc") && fast.contains("batch_samples")) {
    fast["batch_samples_ndc"] = fast["batch_samples"];
  }
}

// Before the presets by ray space (pipeline/presets.h), NDC and 360 scenes read options of their
// own under suffixed keys. The one for the space the checkpoint trained in becomes the plain key,
// and the others go.
void ResolveSpaceSuffixedKeys(const std::string& space, json* config) {
  if (!config->is_object() || !config->contains("fast") || !(*config)["fast"].is_object()) return;
  json& fast = (*config)["fast"];
  struct SuffixedKey {
    const char *suffixed, *plain, *space;
  };
  static const SuffixedKey kKeys[] = {{"batch_samples_ndc", "batch_samples", "ndc"},
                                      {"lrate_decay_ndc", "lrate_decay", "ndc"},
                                      {"distortion_weight_ndc", "distortion_weight", "ndc"},
                                      {"hash_l2_ndc", "hash_l2", "ndc"},
                                      {"lrate_decay_360", "lrate_decay", "contracted"},
                                      {"budget_decay_360", "budget_decay", "contracted"},
                                      {"distortion_weight_360", "distortion_weight", "contracted"},
                                      {"hash_l2_360", "hash_l2", "contracted"}};
  for (const SuffixedKey& key : kKeys) {
    if (!fast.contains(key.suffixed)) continue;
    if (space == key.space) fast[key.plain] = fast[key.suffixed];
    fast.erase(key.suffixed);
  }
  // fast.finest_resolution_ndc: the NDC grid's finest level, 0 for the grid's own.
  if (fast.contains("finest_resolution_ndc")) {
    const json level = fast["finest_resolution_ndc"];
    fast.erase("finest_resolution_ndc");
    if (space == "ndc" && level.is_number() && level.get<double>() > 0) {
      if (!fast.contains("grid")) fast["grid"] = json::object();
      if (fast["grid"].is_object()) fast["grid"]["finest_resolution"] = level;
    }
  }
}

PipelineConfig ResolvedConfig(const json& upgraded, const std::string& space, const std::string& source) {
  json config = upgraded;
  ResolveSpaceSuffixedKeys(space, &config);
  PipelineConfig resolved;
  ApplyConfigJson(config, source, &resolved);
  return resolved;
}

}  // namespace

CheckpointInfo ParseCheckpointMetadata(const Checkpoint& checkpoint, const std::string& path) {
  CheckInput(checkpoint.Has(Checkpoint::kConfigKey) && checkpoint.Has(Checkpoint::kStepKey), path,
             "checkpoint holds no configuration or step");
  json meta;
  try {
    meta = json::parse(checkpoint.config_json());
  } catch (const json::exception& e) {
    throw InputError(StrCat(path, ": checkpoint configuration is not valid JSON"));
  }
  CheckInput(meta.is_object() && meta.contains("config") && meta.contains("data"), path,
             "checkpoint configuration lacks 'config' or 'data'");
  CheckInput(meta["config"].is_object(), path, "checkpoint configuration: 'config' is not an object");
  CheckInput(meta["data"].is_string(), path, "checkpoint configuration: 'data' is not a folder name");
  CheckInput(!meta.contains("llff_downsample") || meta["llff_downsample"].is_number_integer(), path,
             "checkpoint configuration: 'llff_downsample' is not an integer");
  CheckInput(!meta.contains("space") || meta["space"].is_string(), path,
             "checkpoint configuration: 'space' is not a name");
  UpgradeCheckpointConfig(&meta["config"]);
  CheckpointInfo info;
  info.upgraded_config = meta["config"];
  if (meta.contains("space")) info.trained_space = meta["space"].get<std::string>();
  if (meta.contains("llff_downsample")) info.upgraded_config["llff_downsample"] = meta["llff_downsample"];
  // Unknown: a box scene's until ConfigFor knows the scene (the options that load it are the same).
  info.config = ResolvedConfig(info.upgraded_config, info.trained_space.empty() ? "box" : info.trained_space,
                               StrCat(path, " config"));
  info.data_dir = meta["data"].get<std::string>();
  return info;
}

PipelineConfig CheckpointInfo::ConfigFor(const PreparedScene& scene) const {
  if (!trained_space.empty()) return config;
  return ResolvedConfig(upgraded_config, RaySpaceName(scene.space), "checkpoint config");
}

std::unique_ptr<TrainableModel> MakeCheckpointModel(const CheckpointInfo& info, const PreparedScene* scene) {
  return MakeModel(info.ConfigFor(*scene), scene);
}

void ReportSetup(const LoadedScene& loaded, const PipelineConfig& config, const std::string& out_dir) {
  const PreparedScene& p = loaded.prepared;
  json setup;
  setup["data"] = loaded.data_dir;
  setup["format"] = loaded.format == SceneFormat::kLlff ? "llff" : "blender";
  setup["scene_kind"] = SceneKindName(p.kind);
  setup["model"] = config.model;
  setup["views"] = {{"train", p.ViewsInSplit(Split::kTrain).size()}, {"test", p.ViewsInSplit(Split::kTest).size()}};
  const PinholeCamera& camera = p.views.front().camera;
  setup["resolution"] = {camera.width, camera.height};
  std::vector<SetupChoice> choices = p.choices;
  if (loaded.format == SceneFormat::kLlff) {
    choices.push_back({"images", StrCat("images_", loaded.llff_downsample),
                       config.llff_downsample == 0
                           ? StrCat("default: the largest image set of at most ", kMaxTrainingPixels / 1e6, " megapixels")
                           : "set by option"});
  }
  if (config.model == "fast") {
    choices.push_back({"empty_space", "occupancy grid",
                       StrCat(config.fast.occupancy.resolution, "^3 cells skip samples where the density is low")});
    const bool random = TrainsOnRandomBackgrounds(config.fast, p);
    choices.push_back({"training_background", random ? "random colour per ray" : "none",
                       random ? (p.has_alpha ? "RGBA images: the field must learn transparency, not paint the background"
                                             : "opaque photos: any transparency left on a ray costs loss, so rays become opaque")
                              : (p.space.contracted ? "the contracted space holds the photos' real background out to infinity"
                                                    : "set by option")});
    choices.push_back(
        config.fast.error_sampling > 0
            ? SetupChoice{"ray_sampling", "error map",
                          StrCat(config.fast.error_sampling * 100, "% of each step's rays where ",
                                 ErrorMapSampler::kCellPixels, "x", ErrorMapSampler::kCellPixels,
                                 "-pixel cells' recent error is high, weighed (p_uniform / p)^",
                                 config.fast.error_sampling_correction)}
            : SetupChoice{"ray_sampling", "shuffled epochs", "every training pixel once per epoch, in random order"});
    std::string precision_reason;
    const bool bf16 = ResolveMlpPrecision(config.fast.field, &precision_reason) == DensePrecision::kBf16;
    choices.push_back({"mlp_precision", bf16 ? "bf16 products, fp32 sums" : "fp32", precision_reason});
    std::string camera_reason;
    const bool refine = RefinesCameras(config.fast, p, &camera_reason);
    choices.push_back({"camera_refinement", refine ? "on" : "off", camera_reason});
    choices.push_back(FastLearningRateChoice(config.fast));
    const double distortion = config.fast.distortion_weight;
    if (distortion > 0) {
      choices.push_back({"distortion_loss", StrCat("x", distortion),
                         "mip-NeRF 360's distortion loss turns fog into surfaces that rays cross in few samples"});
    }
    const double hash_l2 = config.fast.hash_l2;
    if (hash_l2 > 0) {
      choices.push_back({"hash_weight_decay", StrCat("x", hash_l2),
                         "pulls the hash entries that few training rays constrain towards 0"});
    }
  } else {
    choices.push_back({"empty_space", "hierarchical sampling",
                       "the seed model places its fine samples by the coarse weights"});
  }
  // What the presets set (before the config file and the flags, which may have changed some of it).
  for (const AppliedPreset& preset : config.presets) {
    choices.push_back({"preset", preset.name, StrCat(preset.reason, " (", PresetValuesText(preset.values), ")")});
  }
  json table = json::array();
  std::printf("Scene setup (%s, %s, %dx%d, %zu train / %zu test views):\n", SceneKindName(p.kind),
              loaded.format == SceneFormat::kLlff ? "LLFF" : "Blender", camera.width, camera.height,
              p.ViewsInSplit(Split::kTrain).size(), p.ViewsInSplit(Split::kTest).size());
  for (const SetupChoice& choice : choices) {
    std::printf("  %-18s %-24s %s\n", choice.name.c_str(), choice.value.c_str(), choice.reason.c_str());
    table.push_back({{"name", choice.name}, {"value", choice.value}, {"reason", choice.reason}});
  }
  std::fflush(stdout);
  setup["choices"] = table;
  WriteStringAtomically((fs::path(out_dir) / "setup.json").string(), setup.dump(2) + "\n");
}

void RefuseOutputInsideInput(const std::string& out_dir, const std::string& input_dir) {
  std::error_code error;
  auto normal = [&](const std::string& dir) {
    fs::path path = fs::weakly_canonical(fs::absolute(dir), error).lexically_normal();
    return path.filename().empty() ? path.parent_path() : path;  // no trailing separator
  };
  const fs::path out = normal(out_dir), input = normal(input_dir);
  const auto [end, unused] = std::mismatch(input.begin(), input.end(), out.begin(), out.end());
  CheckInput(end != input.end(), out_dir, "is inside the input folder ", input.string(),
             "; write outputs to a folder outside it so that the scene stays as it is");
}

void EnsureWritableFolder(const std::string& dir) {
  std::error_code error;
  fs::create_directories(dir, error);
  CheckInput(!error && fs::is_directory(dir), dir, "cannot create output folder",
             error ? StrCat(" (", error.message(), ")") : "");
  const fs::path probe = fs::path(dir) / ".write_test";
  {
    std::ofstream out(probe);
    CheckInput(static_cast<bool>(out << "x"), dir, "output folder is not writable");
  }
  fs::remove(probe, error);
}

}  // namespace nerf
