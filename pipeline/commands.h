// The subcommands of `nerf`, each parse-checked by main.cc and run here; each returns the exit code.
#ifndef PIPELINE_COMMANDS_H_
#define PIPELINE_COMMANDS_H_

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "datasets/scene.h"
#include "nerf/cameras/path_choice.h"
#include "pipeline/presets.h"
#include "pipeline/scene_geometry.h"
#include "sfm/pose_pipeline.h"

namespace nerf {

using Clock = std::chrono::steady_clock;

// One option set on the command line: its registry key (pipeline/config.h), its text as typed, and
// the flag that gave it (--ndc, or --set for any key).
struct OptionOverride {
  std::string flag, key, value;
};

// The command line's configuration: a config file, then options in the order given.
struct ConfigOverrides {
  std::string config_file;
  std::vector<OptionOverride> values;
  bool Has(const std::string& key) const {
    for (const OptionOverride& o : values) {
      if (o.key == key) return true;
    }
    return false;
  }
};

struct TrainArgs {
  std::string data_dir, out_dir;
  ConfigOverrides overrides;
  bool resume = false;
  // Whose presets apply (pipeline/presets.h): the budget when neither the config file nor the
  // flags set one, and the command's own.
  TrainingCommand command = TrainingCommand::kTrain;
};
// Returns 0, or 130 when stopped by Ctrl-C (after saving a checkpoint).
int RunTrain(const TrainArgs& args, Clock::time_point process_start);

struct EvalArgs {
  std::string checkpoint, data_dir, split = "test", out_dir;
  bool json = false;
  bool allow_other_scene = false;  // evaluate on a scene other than the one trained on
  // Fit each held-out camera's pose to its photo with the model frozen before scoring it (BARF's
  // protocol for models trained with camera refinement); the JSON says which poses were used.
  bool refine_test_poses = false;
  int pose_fit_steps = 0;  // steps of that fit; 0: the checkpoint's fast.pose_fit_steps
};
int RunEval(const EvalArgs& args);

struct RenderArgs {
  // path: auto, capture, spiral, orbit, circle, test, or a camera_path .json file
  // (pipeline/camera_path_file.h).
  std::string checkpoint, data_dir, path = "auto", out_dir;
  int frames = 120;         // frames of a generated path (a path file has its own)
  double scale = 1.0;       // resolution relative to training (or to the path file's size)
  int fps = 30;
  bool png = false;         // also write OUT/frames/ (pipeline/frame_files.h)
  bool allow_other_scene = false;
  std::string write_path;    // write the path to this camera_path.json and render nothing
  std::string frames_range;  // "A:B": render frames A..B-1 of the path into OUT/frames/, no video
  std::string assemble_dir;  // encode the frames in this folder into OUT's videos; renders nothing
};
struct RenderOutcome {
  PathChoice path;  // the path rendered and why
  int frames = 0, width = 0, height = 0;
  double seconds_per_frame = 0;
};
// Renders the path (or writes it, or a shard of it) and says what it rendered.
RenderOutcome RenderVideo(const RenderArgs& args);
// RenderVideo, or the assembly of rendered frames into videos.
int RunRender(const RenderArgs& args);

struct ExportArgs {
  std::string what;  // mesh, points, cameras, viewer or all
  std::string checkpoint, data_dir, out;  // out: a file (mesh, points) or a folder (cameras, viewer, all)
  std::string viewer_mesh, viewer_points;  // viewer: the files to show
  GeometryExportOptions geometry;
};
int RunExport(const ExportArgs& args);

// `nerf export all` and `nerf run`'s last stage: OUT/export/mesh.ply, OUT/export/points.ply,
// OUT/export/cameras/ and OUT/viewer/index.html.
struct ExportedScene {
  GeometryExportResult mesh, points;  // their seconds leave out rendering the views (render_seconds)
  double render_seconds = 0;
  std::string cameras_dir, viewer;
};
ExportedScene ExportEverything(const TrainableModel& model, const LoadedScene& loaded, const PipelineConfig& config,
                               const std::string& out_dir, const GeometryExportOptions& options);
// ExportEverything for a checkpoint, on the scene it was trained on.
ExportedScene ExportCheckpoint(const std::string& checkpoint, const std::string& out_dir,
                               const GeometryExportOptions& options);
void PrintExported(const ExportedScene& exported);

struct PosesArgs {
  std::string images_dir, scene_dir;
  int sift_size = ColmapOptions().max_image_size;
  int max_features = ColmapOptions().max_num_features;
  std::string matcher = "auto";
  double max_camera_isolation = PosePipelineOptions().max_camera_isolation;
};
int RunPoses(const PosesArgs& args);

struct RunArgs {
  std::string images_dir, out_dir;
  PosesArgs poses;
  ConfigOverrides overrides;  // without a budget, RunBudgetMinutes of the scene's kind
  int frames = 120;
  double video_scale = 1.0;   // video resolution relative to training
  std::string video_path = "auto";  // RenderArgs::path
  GeometryExportOptions geometry;     // the 3D export's
};
int RunEndToEnd(const RunArgs& args, Clock::time_point process_start);

struct OptionsArgs {
  bool markdown = false;  // docs/OPTIONS.md's generated part
};
// One subcommand's flags as its --help lists them (main.cc reads them off the parser).
struct CommandFlags {
  struct Flag {
    std::string names, help;
    bool required = false;
  };
  std::string command, description;
  std::vector<Flag> flags;
};
// `nerf options`: every training option with its default, values, help and the presets that set
// it, then every subcommand's flags; `markdown`: the same as docs/OPTIONS.md's tables.
int RunOptions(const OptionsArgs& args, const std::vector<CommandFlags>& commands);

}  // namespace nerf

#endif  // PIPELINE_COMMANDS_H_
