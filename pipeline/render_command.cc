#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "nerf/cameras/camera_path.h"
#include "nerf/cameras/path_choice.h"
#include "pipeline/camera_path_file.h"
#include "pipeline/commands.h"
#include "pipeline/frame_files.h"
#include "pipeline/progress.h"
#include "pipeline/session.h"
#include "pipeline/video.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

bool IsPathFile(const std::string& path) { return fs::path(path).extension() == ".json"; }

// The path `--path` names, as a path file (the one form every render takes: see camera_path_file.h).
CameraPathFile ResolvePath(const RenderArgs& args, const PreparedScene& scene, const std::string& data_dir,
                           PathChoice* choice) {
  if (IsPathFile(args.path)) {
    CameraPathFile file = ReadCameraPathFile(args.path);
    file.width = std::max(2, static_cast<int>(std::lround(file.width * args.scale)));
    file.height = std::max(2, static_cast<int>(std::lround(file.height * args.scale)));
    *choice = {"file", StrCat("the ", file.cameras.size(), " cameras of ", args.path)};
    return file;
  }
  *choice = args.path == "auto" ? ChooseAutoPath(scene, args.frames) : PathChoice{args.path, "chosen with --path"};
  const PinholeCamera& camera = scene.views.front().camera;
  const int width = std::max(2, static_cast<int>(std::lround(camera.width * args.scale)));
  const int height = std::max(2, static_cast<int>(std::lround(camera.height * args.scale)));
  const double fov = VerticalFovDegrees(camera);
  std::vector<Eigen::Matrix4d> poses;
  if (choice->name == "spiral") {
    poses = SpiralPath(scene, args.frames);
  } else if (choice->name == "circle") {
    poses = CirclePath(scene, args.frames);
  } else if (choice->name == "orbit") {
    poses = OrbitPath(scene, args.frames);
  } else if (choice->name == "capture") {
    poses = CapturePath(scene, args.frames);
  } else if (choice->name == "test") {
    for (int v : scene.ViewsInSplit(Split::kTest)) poses.push_back(scene.views[v].world_from_cam);
    CheckInput(!poses.empty(), data_dir, "has no test views for --path test");
  } else {
    throw InputError(
        StrCat("--path: expected auto, capture, spiral, orbit, circle, test or a camera_path .json file, got '",
               args.path, "'"));
  }
  return PathFileFromPoses(scene, poses, width, height, fov);
}

// "A:B" -> [A, B) within [0, n).
std::pair<int, int> ParseFramesRange(const std::string& text, int n) {
  const size_t colon = text.find(':');
  int a = -1, b = -1;
  try {
    CheckInput(colon != std::string::npos, "--frames-range", "expected A:B (frames A to B-1), got '", text, "'");
    size_t used_a = 0, used_b = 0;
    a = std::stoi(text.substr(0, colon), &used_a);
    b = std::stoi(text.substr(colon + 1), &used_b);
    CheckInput(used_a == colon && used_b == text.size() - colon - 1, "--frames-range",
               "expected A:B (frames A to B-1), got '", text, "'");
  } catch (const std::logic_error&) {
    throw InputError(StrCat("--frames-range: expected A:B (frames A to B-1), got '", text, "'"));
  }
  CheckInput(a >= 0 && a < b && b <= n, "--frames-range", text, " is outside the path: it has ", n,
             " frames, so A:B needs 0 <= A < B <= ", n);
  return {a, b};
}

int AssembleFrames(const RenderArgs& args) {
  const int n = CountFrameFiles(args.assemble_dir);
  EnsureWritableFolder(args.out_dir);
  const Image first = ReadRgbFrame(args.assemble_dir, 0);
  const std::string rgb_path = (fs::path(args.out_dir) / "video_rgb.mp4").string();
  const std::string disp_path = (fs::path(args.out_dir) / "video_disparity.mp4").string();
  VideoWriter rgb_video(rgb_path, first.width, first.height, args.fps);
  std::vector<std::vector<float>> disparities;
  Progress progress("assemble", n, "frames");
  for (int i = 0; i < n; ++i) {
    if (StopRequested()) throw Interrupted(StrCat(rgb_path, ": stopped; no video written"));
    const Image rgb = i == 0 ? first : ReadRgbFrame(args.assemble_dir, i);
    CheckInput(rgb.width == first.width && rgb.height == first.height, fs::path(args.assemble_dir) / RgbFrameName(i),
               "is ", rgb.width, "x", rgb.height, ", frame 0 ", first.width, "x", first.height);
    rgb_video.AddFrame(rgb);
    disparities.push_back(ReadDisparityFrame(args.assemble_dir, i, first.width, first.height));
    progress.Update(i + 1);
  }
  rgb_video.Finish();
  WriteDisparityVideo(disp_path, disparities, first.width, first.height, args.fps);
  progress.Finish();
  std::printf("Video (%d frames from %s, %dx%d, %s): %s\nDisparity video: %s\n", n, args.assemble_dir.c_str(),
              first.width, first.height, rgb_video.codec().c_str(), rgb_path.c_str(), disp_path.c_str());
  return 0;
}

}  // namespace

RenderOutcome RenderVideo(const RenderArgs& args) {
  const Checkpoint checkpoint = LoadCheckpoint(args.checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, args.checkpoint);
  CheckInput(args.frames >= 1, "--frames", "must be >= 1");
  CheckInput(args.scale > 0 && args.scale <= 4, "--scale", "must be in (0, 4]");
  const bool write_path_only = !args.write_path.empty();
  if (!write_path_only) EnsureWritableFolder(args.out_dir);
  const std::string data_dir = args.data_dir.empty() ? info.data_dir : args.data_dir;
  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/false);
  CheckSceneMatchesCheckpoint(checkpoint, args.checkpoint, loaded, args.allow_other_scene);
  const PreparedScene& scene = loaded.prepared;

  RenderOutcome outcome;
  CameraPathFile path_file = ResolvePath(args, scene, data_dir, &outcome.path);
  path_file.fps = args.fps;
  const std::vector<RenderFrame> frames = RenderFramesOf(path_file, scene);
  std::printf("Camera path: %s (%zu frames): %s\n", outcome.path.name.c_str(), frames.size(),
              outcome.path.reason.c_str());
  if (write_path_only) {
    WriteCameraPathFile(args.write_path, path_file);
    std::printf("Camera path file: %s (render it with --path %s)\n", args.write_path.c_str(), args.write_path.c_str());
    return outcome;
  }
  int first = 0, end = static_cast<int>(frames.size());
  const bool shard = !args.frames_range.empty();
  if (shard) std::tie(first, end) = ParseFramesRange(args.frames_range, end);

  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &scene);
  model->LoadState(checkpoint);
  model->PrepareForRendering();
  const int width = frames.front().camera.width, height = frames.front().camera.height;
  const std::string frames_dir = (fs::path(args.out_dir) / "frames").string();
  const std::string rgb_path = (fs::path(args.out_dir) / "video_rgb.mp4").string();
  const std::string disp_path = (fs::path(args.out_dir) / "video_disparity.mp4").string();
  if (shard || args.png) fs::create_directories(frames_dir);
  std::unique_ptr<VideoWriter> rgb_video;
  if (!shard) rgb_video = std::make_unique<VideoWriter>(rgb_path, width, height, args.fps);
  std::vector<std::vector<float>> disparities;
  Progress progress("render", end - first, "frames");
  const auto start = std::chrono::steady_clock::now();
  for (int i = first; i < end; ++i) {
    if (StopRequested()) {
      throw Interrupted(shard || args.png ? StrCat("stopped after frame ", i - 1, "; the frames written so far are kept in ",
                                                   frames_dir, shard ? "" : ", no video written")
                                          : StrCat(rgb_path, ": stopped; no video written"));
    }
    const RenderedImage frame = model->Render(frames[i].camera, frames[i].world_from_cam);
    const Image rgb = QuantizedRgb(frame.rgb);
    if (shard || args.png) WriteFrameFiles(frames_dir, i, rgb, frame.disparity);
    if (rgb_video) rgb_video->AddFrame(rgb);
    if (!shard) disparities.push_back(frame.disparity);
    progress.Update(i - first + 1);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  outcome.frames = end - first;
  outcome.width = width;
  outcome.height = height;
  outcome.seconds_per_frame = seconds / outcome.frames;
  progress.Finish();
  std::printf("Rendered %d frames of %dx%d in %.1f s: %.3f s per frame\n", outcome.frames, width, height, seconds,
              outcome.seconds_per_frame);
  if (shard) {
    std::printf("Frames %d to %d: %s (encode all frames with nerf render --assemble %s -o OUT)\n", first, end - 1,
                frames_dir.c_str(), frames_dir.c_str());
    return outcome;
  }
  rgb_video->Finish();
  WriteDisparityVideo(disp_path, disparities, width, height, args.fps);
  WriteCameraPathFile((fs::path(args.out_dir) / "camera_path.json").string(), path_file);
  std::printf("Video (%zu frames, %dx%d, %s): %s\nDisparity video: %s\n", frames.size(), width, height,
              rgb_video->codec().c_str(), rgb_path.c_str(), disp_path.c_str());
  return outcome;
}

int RunRender(const RenderArgs& args) {
  if (!args.assemble_dir.empty()) return AssembleFrames(args);
  RenderVideo(args);
  return 0;
}

}  // namespace nerf
