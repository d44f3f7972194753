// `nerf export mesh|points|cameras|viewer|all`: the 3D results of a checkpoint, in the input's world frame.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "nerf/models/fast/fast_model_config.h"
#include "pipeline/camera_export.h"
#include "pipeline/commands.h"
#include "pipeline/scene_geometry.h"
#include "pipeline/session.h"
#include "pipeline/viewer_page.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

// A 360 capture's background out to where the contraction has squeezed it 7:8 (|x| = 4).
constexpr double kBackgroundReach = 4.0;

SubjectRegion SubjectOf(const PreparedScene& scene, const PipelineConfig& config, bool with_background) {
  SubjectRegion subject;
  if (scene.space.ndc) {
    subject.description = "the scene between its near and far bounds";
    return subject;
  }
  subject.bounded = true;
  if (scene.space.contracted) {
    const double reach = with_background ? kBackgroundReach : 1.0;
    subject.min = Eigen::Vector3d::Constant(-reach);
    subject.max = Eigen::Vector3d::Constant(reach);
    subject.description = with_background ? "the subject and its background (the cube of radius 4 of the scene's frame)"
                                          : "the unit cube around the subject (the background left out)";
    return subject;
  }
  const SamplingBox box = MakeSamplingBox(scene, config.fast);
  subject.min = box.min.cast<double>();
  subject.max = box.max.cast<double>();
  subject.description = "the scene's box";
  return subject;
}

// Every view's pose in the prepared scene's frame and the focal scale: as training refined them,
// or as given (*refined says which).
std::vector<Eigen::Matrix4d> ModelCameras(const TrainableModel& model, const LoadedScene& loaded, double* focal_scale,
                                          bool* refined = nullptr) {
  std::vector<Eigen::Matrix4d> poses;
  *focal_scale = 1;
  const bool from_model = model.RefinedCameras(&poses, focal_scale);
  if (!from_model) {
    poses.clear();
    *focal_scale = 1;
    for (const PreparedView& view : loaded.prepared.views) poses.push_back(view.world_from_cam);
  }
  if (refined) *refined = from_model;
  return poses;
}

// The training cameras in the input's world frame (refined where training refined them).
std::vector<ViewerCamera> TrainingCamerasInWorld(const TrainableModel& model, const LoadedScene& loaded) {
  double focal_scale = 1;
  const std::vector<Eigen::Matrix4d> poses = ModelCameras(model, loaded, &focal_scale);
  std::vector<ViewerCamera> cameras;
  for (int v : loaded.prepared.ViewsInSplit(Split::kTrain)) {
    ViewerCamera camera;
    camera.camera_to_world = WorldPoseFromNormalised(loaded.prepared, poses[v]);
    camera.intrinsics = loaded.prepared.views[v].camera;
    camera.intrinsics.fx *= focal_scale;
    camera.intrinsics.fy *= focal_scale;
    cameras.push_back(camera);
  }
  return cameras;
}

// Frusta a twentieth of the cameras' spread deep.
double FrustumDepth(const std::vector<ViewerCamera>& cameras) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const ViewerCamera& camera : cameras) {
    lo = lo.cwiseMin(camera.camera_to_world.block<3, 1>(0, 3));
    hi = hi.cwiseMax(camera.camera_to_world.block<3, 1>(0, 3));
  }
  return std::max(1e-6, 0.05 * (hi - lo).norm());
}

}  // namespace

ExportedScene ExportEverything(const TrainableModel& model, const LoadedScene& loaded, const PipelineConfig& config,
                               const std::string& out_dir, const GeometryExportOptions& options) {
  ExportedScene exported;
  const fs::path folder = fs::path(out_dir) / "export";
  const SubjectRegion subject = SubjectOf(loaded.prepared, config, options.with_background);
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const std::vector<LiftedView> views = LiftTrainingViews(model, loaded.prepared, subject, options);
  exported.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  exported.mesh = ExportMesh(model, views, loaded, subject, (folder / "mesh.ply").string(), options);
  exported.points = ExportPoints(views, loaded, subject, (folder / "points.ply").string(), options);
  double focal_scale = 1;
  const std::vector<Eigen::Matrix4d> poses = ModelCameras(model, loaded, &focal_scale);
  exported.cameras_dir = (folder / "cameras").string();
  WriteCameras(exported.cameras_dir, loaded, poses, focal_scale);
  ViewerContent viewer;
  viewer.mesh_ply = exported.mesh.path;
  viewer.points_ply = exported.points.path;
  viewer.cameras = TrainingCamerasInWorld(model, loaded);
  viewer.frustum_depth = FrustumDepth(viewer.cameras);
  exported.viewer = (fs::path(out_dir) / "viewer" / "index.html").string();
  WriteViewerPage((fs::path(out_dir) / "viewer").string(), viewer);
  return exported;
}

void PrintExported(const ExportedScene& exported) {
  std::printf("Rendered the %d training views of %s in %.1f s\n", exported.mesh.views, exported.mesh.subject.c_str(),
              exported.render_seconds);
  std::printf("Mesh: %zu vertices, %zu triangles of %s, %s, in %.1f s: %s\n", exported.mesh.vertices,
              exported.mesh.triangles, exported.mesh.subject.c_str(), exported.mesh.method.c_str(),
              exported.mesh.seconds, exported.mesh.path.c_str());
  std::printf("Point cloud: %zu points of %s in %.1f s: %s\n", exported.points.points, exported.points.subject.c_str(),
              exported.points.seconds, exported.points.path.c_str());
  std::printf("Cameras: %s (poses_bounds.npy, transforms.json)\nViewer: %s\n", exported.cameras_dir.c_str(),
              exported.viewer.c_str());
}

ExportedScene ExportCheckpoint(const std::string& checkpoint_path, const std::string& out_dir,
                               const GeometryExportOptions& options) {
  const Checkpoint checkpoint = LoadCheckpoint(checkpoint_path);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, checkpoint_path);
  const LoadedScene loaded = LoadSceneForTraining(info.data_dir, info.config, /*load_images=*/false);
  CheckSceneMatchesCheckpoint(checkpoint, checkpoint_path, loaded, /*allow_other_scene=*/false);
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &loaded.prepared);
  model->LoadState(checkpoint);
  return ExportEverything(*model, loaded, info.config, out_dir, options);
}

int RunExport(const ExportArgs& args) {
  const Checkpoint checkpoint = LoadCheckpoint(args.checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, args.checkpoint);
  args.geometry.Check();
  const std::string data_dir = args.data_dir.empty() ? info.data_dir : args.data_dir;
  if (args.data_dir.empty() && !fs::exists(data_dir)) {
    throw InputError(StrCat(args.checkpoint, ": its scene folder ", data_dir,
                            " is not there any more; give the folder where it is now with --data"));
  }
  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/false);
  CheckSceneMatchesCheckpoint(checkpoint, args.checkpoint, loaded, /*allow_other_scene=*/false);
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &loaded.prepared);
  model->LoadState(checkpoint);

  if (args.what == "all") {
    PrintExported(ExportEverything(*model, loaded, info.config, args.out, args.geometry));
    return 0;
  }
  if (args.what == "viewer") {
    CheckInput(!args.viewer_mesh.empty() || !args.viewer_points.empty(), "nerf export viewer",
               "give the mesh (--mesh FILE.ply) or the point cloud (--points-file FILE.ply) to show");
    ViewerContent viewer;
    viewer.mesh_ply = args.viewer_mesh;
    viewer.points_ply = args.viewer_points;
    viewer.cameras = TrainingCamerasInWorld(*model, loaded);
    viewer.frustum_depth = FrustumDepth(viewer.cameras);
    WriteViewerPage(args.out, viewer);
    std::printf("Viewer: %s\n", (fs::path(args.out) / "index.html").string().c_str());
    return 0;
  }
  if (args.what == "cameras") {
    double focal_scale = 1;
    bool refined = false;
    const std::vector<Eigen::Matrix4d> poses = ModelCameras(*model, loaded, &focal_scale, &refined);
    WriteCameras(args.out, loaded, poses, focal_scale);
    std::printf("Cameras (%zu views, %s, in the frame of %s): %s (poses_bounds.npy, transforms.json)\n", poses.size(),
                refined ? "as training refined them" : "as given", data_dir.c_str(), args.out.c_str());
    return 0;
  }
  const SubjectRegion subject = SubjectOf(loaded.prepared, info.config, args.geometry.with_background);
  const auto start = std::chrono::steady_clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  if (args.what == "mesh") {
    const GeometryExportResult result =
        ExportMesh(*model, LiftTrainingViews(*model, loaded.prepared, subject, args.geometry), loaded, subject,
                   args.out, args.geometry);
    std::printf("Mesh: %zu vertices, %zu triangles of %s, %s, in %.1f s: %s\n", result.vertices, result.triangles,
                result.subject.c_str(), result.method.c_str(), seconds(), result.path.c_str());
    return 0;
  }
  if (args.what == "points") {
    const GeometryExportResult result = ExportPoints(LiftTrainingViews(*model, loaded.prepared, subject, args.geometry),
                                                     loaded, subject, args.out, args.geometry);
    std::printf("Point cloud: %zu points of %s, from %d training views in %.1f s: %s\n", result.points,
                result.subject.c_str(), result.views, seconds(), result.path.c_str());
    return 0;
  }
  throw InputError(StrCat("nerf export: expected mesh, points, cameras, viewer or all, got '", args.what, "'"));
}

}  // namespace nerf
