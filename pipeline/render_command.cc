#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "nerf/cameras/camera_path.h"
#include "pipeline/commands.h"
#include "pipeline/progress.h"
#include "pipeline/session.h"
#include "pipeline/video.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

int RunRender(const RenderArgs& args) {
  const Checkpoint checkpoint = LoadCheckpoint(args.checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, args.checkpoint);
  CheckInput(args.frames >= 1, "--frames", "must be >= 1");
  CheckInput(args.scale > 0 && args.scale <= 4, "--scale", "must be in (0, 4]");
  EnsureWritableFolder(args.out_dir);
  const std::string data_dir = args.data_dir.empty() ? info.data_dir : args.data_dir;
  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/false);
  CheckSceneMatchesCheckpoint(checkpoint, args.checkpoint, loaded, args.allow_other_scene);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &scene);
  model->LoadState(checkpoint);

  std::string path = args.path;
  if (path == "auto") {
    path = scene.kind == SceneKind::kForwardFacing ? "spiral" : scene.kind == SceneKind::k360 ? "orbit" : "circle";
  }
  std::vector<Eigen::Matrix4d> poses;
  if (path == "spiral") {
    poses = SpiralPath(scene, args.frames);
  } else if (path == "circle") {
    poses = CirclePath(scene, args.frames);
  } else if (path == "orbit") {
    poses = OrbitPath(scene, args.frames);
  } else if (path == "test") {
    for (int v : scene.ViewsInSplit(Split::kTest)) poses.push_back(scene.views[v].world_from_cam);
    CheckInput(!poses.empty(), data_dir, "has no test views for --path test");
  } else {
    throw InputError(StrCat("--path: expected auto, spiral, orbit, circle or test, got '", args.path, "'"));
  }
  PinholeCamera camera = scene.views.front().camera;
  camera.width = std::max(2, static_cast<int>(camera.width * args.scale));
  camera.height = std::max(2, static_cast<int>(camera.height * args.scale));
  camera.fx *= args.scale;
  camera.fy *= args.scale;
  camera.cx *= args.scale;
  camera.cy *= args.scale;

  const std::string rgb_path = (fs::path(args.out_dir) / "video_rgb.mp4").string();
  const std::string disp_path = (fs::path(args.out_dir) / "video_disparity.mp4").string();
  if (args.png) fs::create_directories(fs::path(args.out_dir) / "frames");
  VideoWriter rgb_video(rgb_path, camera.width, camera.height);
  std::vector<std::vector<float>> disparities;
  Progress progress("render", poses.size(), "frames");
  model->PrepareForRendering();
  for (size_t i = 0; i < poses.size(); ++i) {
    if (StopRequested()) throw InputError("interrupted: no video written");
    const RenderedImage frame = model->Render(camera, poses[i]);
    rgb_video.AddFrame(frame.rgb);
    if (args.png) {
      char name[32];
      std::snprintf(name, sizeof(name), "%03zu.png", i);
      WriteImage((fs::path(args.out_dir) / "frames" / name).string(), frame.rgb);
    }
    disparities.push_back(frame.disparity);
    progress.Update(i + 1);
  }
  rgb_video.Finish();
  // Disparity normalised over the whole video (1st to 99th percentile), so it does not flicker.
  std::vector<float> all;
  for (const auto& d : disparities) all.insert(all.end(), d.begin(), d.end());
  std::sort(all.begin(), all.end());
  const float lo = all[all.size() / 100], hi = all[all.size() * 99 / 100];
  VideoWriter disp_video(disp_path, camera.width, camera.height);
  for (const auto& d : disparities) disp_video.AddFrame(ColourMapDisparity(d.data(), camera.width, camera.height, lo, hi));
  disp_video.Finish();
  progress.Finish();
  std::printf("Video (%zu frames, %dx%d, %s): %s\nDisparity video: %s\n", poses.size(), camera.width,
              camera.height, rgb_video.codec().c_str(), rgb_path.c_str(), disp_path.c_str());
  return 0;
}

}  // namespace nerf
