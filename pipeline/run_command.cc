#include <algorithm>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "datasets/scene_loader.h"
#include "pipeline/commands.h"
#include "pipeline/report_page.h"
#include "pipeline/run_summary.h"
#include "pipeline/session.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/folder_lock.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

// The pose pipeline's stages from SCENE/colmap/report.json, in the order they ran (the file keeps
// them by name); none where there is no report.
std::vector<StageTime> PosesStages(const std::string& scene_dir) {
  std::vector<StageTime> stages;
  const fs::path poses_report = fs::path(scene_dir) / "colmap" / "report.json";
  if (!fs::exists(poses_report)) return stages;
  const nlohmann::json poses_json = nlohmann::json::parse(ReadFileToString(poses_report.string()));
  if (!poses_json.contains("stages")) return stages;
  for (const auto& [name, seconds] : poses_json["stages"].items()) stages.push_back({"poses: " + name, seconds.get<double>()});
  auto rank = [](const std::string& name) {
    const std::vector<std::string> order = {"video_frames", "feature_extractor", "vocab_tree_builder", "_matcher",
                                            "mapper", "scene_images"};
    for (size_t k = 0; k < order.size(); ++k) {
      if (name.find(order[k]) != std::string::npos) return k;
    }
    return order.size();
  };
  std::stable_sort(stages.begin(), stages.end(),
                   [&](const StageTime& a, const StageTime& b) { return rank(a.name) < rank(b.name); });
  return stages;
}

}  // namespace

int RunEndToEnd(const RunArgs& args, Clock::time_point process_start) {
  EnsureWritableFolder(args.out_dir);
  const FolderLock lock(args.out_dir, "nerf run");
  const std::string scene_dir = (fs::path(args.out_dir) / "scene").string();
  const std::string train_dir = (fs::path(args.out_dir) / "train").string();

  std::printf("== 1/4 poses (COLMAP) ==\n");
  PosesArgs poses = args.poses;
  poses.images_dir = args.images_dir;
  poses.scene_dir = scene_dir;
  RunPoses(poses);
  if (StopRequested()) {
    throw Interrupted(StrCat("stopped after the poses step; its scene is complete in ", scene_dir,
                             ", and nerf run again reuses COLMAP's model"));
  }

  std::printf("== 2/4 training ==\n");
  TrainArgs train;
  train.data_dir = scene_dir;
  train.out_dir = train_dir;
  train.overrides = args.overrides;
  train.command = TrainingCommand::kRun;
  // The training budget counts from the start of training, not of the whole run.
  const int trained = RunTrain(train, Clock::now());
  if (trained != 0) return trained;

  std::printf("== 3/4 video ==\n");
  RenderArgs render;
  render.checkpoint = (fs::path(train_dir) / "final.ckpt").string();
  render.out_dir = args.out_dir;
  render.frames = args.frames;
  render.scale = args.video_scale;
  render.path = args.video_path;
  const auto video_start = Clock::now();
  const RenderOutcome video = RenderVideo(render);
  const double video_seconds = std::chrono::duration<double>(Clock::now() - video_start).count();

  std::printf("== 4/4 3D export ==\n");
  const auto export_start = Clock::now();
  const ExportedScene exported = ExportCheckpoint(render.checkpoint, args.out_dir, args.geometry);
  PrintExported(exported);
  const double export_seconds = std::chrono::duration<double>(Clock::now() - export_start).count();

  // The run's page: the training's, with the poses stages before and the video after.
  ReportPage page = TrainingReportPage(train_dir, args.out_dir);
  page.setup.push_back({"video path", video.path.name, video.path.reason});
  std::vector<StageTime> stages = PosesStages(scene_dir);
  for (const StageTime& stage : page.stages) stages.push_back({"training run: " + stage.name, stage.seconds});
  stages.push_back({"video", video_seconds});
  stages.push_back({"3D export", export_seconds});
  page.stages = stages;
  page.peak_memory_gib = PeakMemoryGiB();
  page.video = "video_rgb.mp4";
  page.disparity_video = "video_disparity.mp4";
  page.viewer = "viewer/index.html";
  page.mesh = "export/mesh.ply";
  page.points = "export/points.ply";
  page.cameras = "export/cameras/transforms.json";
  const std::string page_path = (fs::path(args.out_dir) / "index.html").string();
  WriteReportPage(page_path, page);
  const double minutes = std::chrono::duration<double>(Clock::now() - process_start).count() / 60.0;
  std::printf("Done in %.1f min. Video: %s\n", minutes, (fs::path(args.out_dir) / "video_rgb.mp4").string().c_str());
  std::printf("Report: %s\n", page_path.c_str());
  return 0;
}

}  // namespace nerf
