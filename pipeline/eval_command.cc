#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "pipeline/commands.h"
#include "pipeline/heldout_eval.h"
#include "pipeline/report.h"
#include "pipeline/session.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct PoseChange {
  double rotation_deg = 0, translation = 0;
};

PoseChange ComparePose(const Eigen::Matrix4d& from, const Eigen::Matrix4d& to) {
  const Eigen::Matrix3d relative = to.block<3, 3>(0, 0) * from.block<3, 3>(0, 0).transpose();
  PoseChange change;
  change.rotation_deg = Eigen::AngleAxisd(relative).angle() * 180.0 / M_PI;
  change.translation = (to.block<3, 1>(0, 3) - from.block<3, 1>(0, 3)).norm();
  return change;
}

std::vector<Eigen::Matrix4d> FitHeldOutPoses(TrainableModel* model, const PreparedScene& scene,
                                             const std::vector<int>& views, int steps, double* seconds) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<Eigen::Matrix4d> poses;
  for (int v : views) {
    std::fprintf(stderr, "[eval] fitting the pose of %s\n", scene.views[v].name.c_str());
    poses.push_back(model->FitViewPose(v, steps));
  }
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return poses;
}

}  // namespace

int RunEval(const EvalArgs& args) {
  const Checkpoint checkpoint = LoadCheckpoint(args.checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, args.checkpoint);
  Split split;
  if (args.split == "test") split = Split::kTest;
  else if (args.split == "train") split = Split::kTrain;
  else if (args.split == "val") split = Split::kVal;
  else throw InputError(StrCat("--split: expected test, train or val, got '", args.split, "'"));
  const std::string data_dir = args.data_dir.empty() ? info.data_dir : args.data_dir;
  if (!args.out_dir.empty()) EnsureWritableFolder(args.out_dir);

  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/true);
  CheckSceneMatchesCheckpoint(checkpoint, args.checkpoint, loaded, args.allow_other_scene);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &scene);
  model->LoadState(checkpoint);
  const std::vector<int> views = scene.ViewsInSplit(split);
  CheckInput(!views.empty(), data_dir, "has no ", args.split, " views");

  if (args.pose_fit_steps != 0 && !args.refine_test_poses) {
    throw InputError("--pose-fit-steps is the length of --refine-test-poses' fit; give both or neither");
  }
  const int fit_steps = args.pose_fit_steps != 0 ? args.pose_fit_steps : info.config.fast.pose_fit_steps;
  std::vector<Eigen::Matrix4d> fitted_poses;
  double fit_seconds = 0;
  if (args.refine_test_poses) fitted_poses = FitHeldOutPoses(model.get(), scene, views, fit_steps, &fit_seconds);
  std::vector<Image> rendered;
  const HeldOutMetrics metrics =
      EvaluateFull(*model, scene, views, &rendered, args.refine_test_poses ? &fitted_poses : nullptr);
  json per_view = json::array();
  for (size_t k = 0; k < views.size(); ++k) {
    const PreparedView& view = scene.views[views[k]];
    per_view.push_back({{"name", view.name}, {"psnr", metrics.view_psnr[k]}, {"ssim", metrics.view_ssim[k]}});
    std::string moved;
    if (args.refine_test_poses) {
      const PoseChange change = ComparePose(view.world_from_cam, fitted_poses[k]);
      per_view.back()["pose_fit"] = {{"rotation_deg", change.rotation_deg}, {"translation", change.translation}};
      moved = StrCat("  (pose fitted: moved ", change.rotation_deg, " deg, ", change.translation, " scene units)");
    }
    if (!args.json) {
      std::printf("%-24s PSNR %6.2f dB  SSIM %.4f%s\n", view.name.c_str(), metrics.view_psnr[k], metrics.view_ssim[k],
                  moved.c_str());
    }
    if (!args.out_dir.empty()) {
      WriteImage((fs::path(args.out_dir) / (fs::path(view.name).stem().string() + ".png")).string(), rendered[k]);
    }
  }
  const double seconds_per_view = metrics.render_seconds / views.size();
  if (args.json) {
    json out = {{"psnr", metrics.psnr},
                {"ssim", metrics.ssim},
                {"psnr_of_mean_mse", metrics.psnr_of_mean_mse},
                {"split", args.split},
                {"step", checkpoint.step()},
                {"seconds_per_view", seconds_per_view},
                {"poses", args.refine_test_poses ? "fitted to each held-out photo, model frozen" : "as stored"},
                {"views", per_view}};
    if (args.refine_test_poses) {
      out["pose_fit_steps"] = fit_steps;
      out["pose_fit_seconds"] = fit_seconds;
    }
    std::cout << out.dump() << std::endl;
  } else {
    std::printf("mean over %zu %s views: PSNR %.2f dB  SSIM %.4f  (%.2f s per view)%s\n", views.size(),
                args.split.c_str(), metrics.psnr, metrics.ssim, seconds_per_view,
                args.refine_test_poses ? StrCat(", poses fitted to each photo (", fit_steps,
                                                " steps each, ", fit_seconds, " s in all)").c_str()
                                       : ", stored poses");
  }
  return 0;
}

}  // namespace nerf
