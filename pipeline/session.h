// The pieces the subcommands share: loading a scene folder the way a configuration asks, building
// the configured model, checkpoints that carry their configuration, and stop requests (Ctrl-C).
#ifndef PIPELINE_SESSION_H_
#define PIPELINE_SESSION_H_

#include <atomic>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "datasets/scene_loader.h"
#include "nerf/cameras/scene_setup.h"
#include "nerf/models/model.h"
#include "pipeline/config.h"
#include "util/stop_request.h"

namespace nerf {

struct LoadedScene {
  std::string data_dir;  // absolute
  SceneFormat format = SceneFormat::kLlff;
  int llff_downsample = 1;  // the image folder used (LLFF)
  Scene scene;
  PreparedScene prepared;
};

// Loads and prepares `data_dir` as `config` says (resolving llff_downsample 0 to a folder).
LoadedScene LoadSceneForTraining(const std::string& data_dir, const PipelineConfig& config, bool load_images);

std::unique_ptr<TrainableModel> MakeModel(const PipelineConfig& config, const PreparedScene* scene);

// What a checkpoint's config_json holds: the effective config and where the data came from.
std::string CheckpointMetadata(const PipelineConfig& config, const LoadedScene& loaded);
// What identifies the scene a model was trained on: kind, format, resolution, view count.
nlohmann::json SceneSignature(const LoadedScene& loaded);
// Throws InputError saying what differs when `loaded` is not the scene the checkpoint records,
// unless allow_other.
void CheckSceneMatchesCheckpoint(const Checkpoint& checkpoint, const std::string& checkpoint_path,
                                 const LoadedScene& loaded, bool allow_other);
// The ray space's name as checkpoints record it: ndc, box or contracted.
std::string RaySpaceName(const RaySpace& space);

struct CheckpointInfo {
  PipelineConfig config;  // the run's, upgraded to today's options
  std::string data_dir;
  // The ray space it trained in; empty for checkpoints from before 2026-12-22, which did not say.
  std::string trained_space;
  // The run's configuration on `scene`: `config`, but for a checkpoint that did not record its
  // space, whose options of one space (the suffixed keys of configs before the presets by space)
  // are taken for the space of `scene`, as they were then.
  PipelineConfig ConfigFor(const PreparedScene& scene) const;
  nlohmann::json upgraded_config;  // the config's JSON before the per-space keys were resolved
};
// Reads the configuration and data folder a checkpoint records, upgrading options of earlier
// versions to today's (a test per upgrade in session_test.cc).
CheckpointInfo ParseCheckpointMetadata(const Checkpoint& checkpoint, const std::string& path);
// MakeModel for a checkpoint's model on `scene` (its own, or another with --allow-other-scene, on
// which it keeps the field it trained).
std::unique_ptr<TrainableModel> MakeCheckpointModel(const CheckpointInfo& info, const PreparedScene* scene);

// The setup choices as a table (stdout) and as OUT/setup.json.
void ReportSetup(const LoadedScene& loaded, const PipelineConfig& config, const std::string& out_dir);

// Fails with a clear message if `out_dir` is `input_dir` or inside it.
void RefuseOutputInsideInput(const std::string& out_dir, const std::string& input_dir);

// Fails with a clear message if `dir` cannot be created or written.
void EnsureWritableFolder(const std::string& dir);

}  // namespace nerf

#endif  // PIPELINE_SESSION_H_
