// Camera refinement in training: on the embedded fern, cameras perturbed by 1 degree and 1 % of the
// camera spread come back toward the reference; on the embedded lego, whose cameras are exact,
// they stay where they are.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "datasets/blender_loader.h"
#include "datasets/camera_set_comparison.h"
#include "datasets/llff_loader.h"
#include "nerf/models/fast/fast_model.h"
#include "util/test_util.h"

namespace nerf {
namespace {

std::vector<Eigen::Matrix4d> TrainingPoses(const PreparedScene& scene, const std::vector<Eigen::Matrix4d>& all) {
  std::vector<Eigen::Matrix4d> out;
  for (int v : scene.ViewsInSplit(Split::kTrain)) out.push_back(all[v]);
  return out;
}

// The fast model at the embedded scenes' size, with camera refinement set to `refine_cameras`.
FastModelConfig EmbeddedSceneConfig(const std::string& refine_cameras, int seed) {
  FastModelConfig config;
  config.field.grid.log2_table_size = 17;
  // One grid and batch for both embedded scenes, those the bounds below were set on.
  config.batch_samples = 1 << 17;
  config.refine_cameras = refine_cameras;
  config.seed = seed;
  return config;
}

// The embedded fern (1008x756, forward-facing, NDC): every training camera turned by 1 degree about
// a random axis and moved by 1 % of the camera spread, as bench/camera_goals.sh does on the full
// scene. Once the cameras have moved and settled, the field starts over (restart_field_deg): a new
// field on the corrected cameras, which wait for its start_step before they are refined again, the
// steps counted on, and all of it kept by a checkpoint.
TEST(CameraRefinementTraining, RecoversPerturbedCamerasOfTheEmbeddedFern) {
  LlffOptions llff;
  const PreparedScene truth = PrepareScene(LoadLlffScene(EmbeddedDataDir() + "/fern", llff), {});
  std::vector<Eigen::Matrix4d> true_poses;
  for (const PreparedView& view : truth.views) true_poses.push_back(view.world_from_cam);
  const std::vector<Eigen::Matrix4d> true_train = TrainingPoses(truth, true_poses);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& pose : true_train) mean += pose.block<3, 1>(0, 3) / true_train.size();
  double spread = 0;
  for (const auto& pose : true_train) spread = std::max(spread, 2 * (pose.block<3, 1>(0, 3) - mean).norm());
  PreparedScene perturbed = truth;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (int v : perturbed.ViewsInSplit(Split::kTrain)) {
    Eigen::Matrix4d& pose = perturbed.views[v].world_from_cam;
    const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    const Eigen::Vector3d shift = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(M_PI / 180, axis).toRotationMatrix() * pose.block<3, 3>(0, 0);
    pose.block<3, 1>(0, 3) += 0.01 * spread * shift;
  }
  std::vector<Eigen::Matrix4d> start_poses;
  for (const PreparedView& view : perturbed.views) start_poses.push_back(view.world_from_cam);
  const CameraSetDifference before = CompareCameraSets(TrainingPoses(truth, start_poses), true_train);

  FastModelConfig config = EmbeddedSceneConfig("on", 3);
  // The rest of the NDC scenes' preset ("fast ndc", pipeline/presets.cc), as nerf train gives fern.
  config.lrate_decay = 10;
  config.distortion_weight = 0.01;
  config.hash_l2 = 0.07;
  // The refinement schedule shortened with the run: start_step a third of the default, and no
  // warm-up (CameraRefinement.StepRampsUpOverTheWarmUp tests it): with one, the restart came
  // close to the 400 steps' end, and after it in some runs of one build (multithreaded training
  // is not bit-for-bit repeatable).
  config.cameras.start_step = 100;
  config.cameras.warmup_updates = 0;
  // The good-poses check before the restart: these cameras have moved far more than good ones by
  // then, so it must leave them alone (an event there would be a second one).
  config.cameras.good_poses_check_step = 150;
  config.cameras.good_poses_resume_step = 250;
  // The schedule above was fitted at 96 depth steps, where the cameras have settled by the restart
  // check at step 400 (it runs every 100 steps). At the default 192 the foggy early steps march
  // twice the samples per ray, so each holds about half the rays, and in one of two runs the
  // cameras were still moving at step 400.
  config.ndc_depth_steps = 96;
  FastModel model(config, &perturbed);
  std::vector<int64_t> restarts;
  for (int step = 0; step < 400; ++step) {
    const StepStats stats = model.Step();
    ASSERT_TRUE(stats.non_finite.empty());
    if (!stats.event.empty()) restarts.push_back(model.step());
    EXPECT_EQ(stats.field_restarted, !stats.event.empty()) << model.step();
  }
  ASSERT_EQ(restarts.size(), 1u);
  EXPECT_EQ(model.steps_before_restart(), restarts[0]);
  EXPECT_GE(model.steps_before_restart(), config.cameras.start_step + 100);
  EXPECT_NEAR(model.occupancy().OccupiedFraction(), 1.0, 0.05) << "the restarted field's grid";
  const std::vector<float> corrections_at_restart(model.cameras()->params().begin(), model.cameras()->params().end());
  for (int step = 0; step < 20; ++step) ASSERT_TRUE(model.Step().event.empty());
  EXPECT_EQ(model.step(), 420);
  for (size_t k = 0; k < corrections_at_restart.size(); ++k) {
    EXPECT_EQ(model.cameras()->params()[k], corrections_at_restart[k]) << "refined before start_step: " << k;
  }
  Checkpoint checkpoint;
  model.SaveState(&checkpoint);
  FastModel resumed(config, &perturbed);
  resumed.LoadState(checkpoint);
  EXPECT_EQ(resumed.step(), model.step());
  EXPECT_EQ(resumed.steps_before_restart(), model.steps_before_restart());
  const std::string restart = "field started over at step " + std::to_string(model.steps_before_restart());
  EXPECT_NE(resumed.Describe().find(restart), std::string::npos) << resumed.Describe();
  // From the new field's start_step on, the cameras are refined again.
  while (model.step() < model.steps_before_restart() + config.cameras.start_step + 10) {
    ASSERT_TRUE(model.Step().non_finite.empty());
  }
  EXPECT_NE(model.cameras()->params(), corrections_at_restart) << "refined again with the new field";
  std::vector<Eigen::Matrix4d> refined;
  double focal_scale = 0;
  ASSERT_TRUE(model.RefinedCameras(&refined, &focal_scale));
  const CameraSetDifference after = CompareCameraSets(TrainingPoses(truth, refined), true_train);
  std::cout << "relative rotation error " << before.mean_pairwise_rotation_deg << " -> "
            << after.mean_pairwise_rotation_deg << " deg, centre error " << before.mean_centre_offset << " -> "
            << after.mean_centre_offset << " of the spread; focal x" << focal_scale << "; " << model.Describe() << "\n";
  // Tolerance, after 500-600 steps (most of them refining): the relative rotation error at most a
  // quarter of what it was, the centre error at most half, the focal length within 1 %.
  EXPECT_LT(after.mean_pairwise_rotation_deg, 0.25 * before.mean_pairwise_rotation_deg);
  EXPECT_LT(after.mean_centre_offset, 0.5 * before.mean_centre_offset);
  EXPECT_NEAR(focal_scale, 1.0, 0.01);
}

double HeldOutPsnr(const TrainableModel& model, const PreparedScene& scene) {
  double mse = 0;
  const std::vector<int> views = scene.ViewsInSplit(Split::kTest);
  for (int v : views) {
    const PreparedView& view = scene.views[v];
    mse += MeanSquaredError(model.Render(view.camera, view.world_from_cam).rgb, view.rgb);
  }
  return Psnr(mse / views.size());
}

// Held-out PSNR (stored test poses, all 25 views) of the embedded lego after a short run, as
// `nerf train --steps` runs it (the run's progress drives the schedules).
double TrainedLegoPsnr(const PreparedScene& scene, const std::string& refine_cameras, int steps, int seed,
                       double* moved_deg, double* focal_scale) {
  FastModel model(EmbeddedSceneConfig(refine_cameras, seed), &scene);
  for (int step = 0; step < steps; ++step) {
    model.SetRunProgress(static_cast<double>(step) / steps);
    EXPECT_TRUE(model.Step().non_finite.empty());
  }
  EXPECT_EQ(model.steps_before_restart(), 0) << "exact cameras never restart the field";
  if (moved_deg) {
    std::vector<Eigen::Matrix4d> refined;
    EXPECT_TRUE(model.RefinedCameras(&refined, focal_scale));
    const std::vector<int> train = scene.ViewsInSplit(Split::kTrain);
    *moved_deg = 0;
    for (int v : train) {
      const Eigen::Matrix3d turn = refined[v].block<3, 3>(0, 0) * scene.views[v].world_from_cam.block<3, 3>(0, 0).transpose();
      *moved_deg += Eigen::AngleAxisd(turn).angle() * 180 / M_PI / train.size();
    }
    std::cout << model.Describe() << "\n";
  }
  return HeldOutPsnr(model, scene);
}

// Exact cameras: refinement (default options, from step 300) must leave them in place: a mean turn
// under 0.06 deg (a tenth of a pixel at this size) and the focal length within 0.2 %. Whether it
// costs held-out PSNR is not asserted here: two runs of one seed without refinement already end
// 0.1-0.4 dB apart at this size (threads sum in varying order, and training amplifies it). The
// floor below only catches a refinement that breaks the field.
TEST(CameraRefinementTraining, LeavesTheExactCamerasOfTheEmbeddedLegoInPlace) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  const int steps = 600, seed = 3;
  double moved_deg = 0, focal_scale = 0;
  const double psnr = TrainedLegoPsnr(scene, "on", steps, seed, &moved_deg, &focal_scale);
  std::cout << "held-out PSNR after " << steps << " steps with refinement " << psnr << " dB; the cameras turned by "
            << moved_deg << " deg on average, focal x" << focal_scale << "\n";
  EXPECT_LT(moved_deg, 0.06);
  EXPECT_NEAR(focal_scale, 1.0, 0.002);
  EXPECT_GT(psnr, 27.0);
}

// Exact cameras at the good-poses check (its schedule shortened with the run): their corrections
// are zeroed there and held until the resume step, also across a checkpoint, then refined again;
// with no resume step (the default), held to the end.
TEST(CameraRefinementTraining, HoldsTheExactCamerasOfTheEmbeddedLegoAfterTheGoodPosesCheck) {
  const PreparedScene scene = PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small"), {});
  FastModelConfig config = EmbeddedSceneConfig("on", 3);
  config.cameras.start_step = 50;
  config.cameras.good_poses_check_step = 150;
  config.cameras.good_poses_resume_step = 200;
  FastModel model(config, &scene);
  std::vector<int64_t> events;
  double moved_before_check = 0;
  while (model.step() < config.cameras.good_poses_check_step + 20) {
    const StepStats stats = model.Step();
    ASSERT_TRUE(stats.non_finite.empty());
    if (model.step() == config.cameras.good_poses_check_step - 1) {
      moved_before_check = MeanRotationCorrectionDeg(*model.cameras());
    }
    if (!stats.event.empty()) events.push_back(model.step());
  }
  EXPECT_GT(moved_before_check, 0.0) << "refined before the check";
  EXPECT_LT(moved_before_check, config.cameras.good_poses_deg);
  ASSERT_EQ(events, std::vector<int64_t>{config.cameras.good_poses_check_step});
  auto all_zero = [](const std::vector<float>& p) {
    return std::all_of(p.begin(), p.end(), [](float x) { return x == 0.0f; });
  };
  EXPECT_TRUE(all_zero(model.cameras()->params())) << "held after the check";
  EXPECT_EQ(model.cameras()->adam().step(), 0) << "with a new optimiser";
  Checkpoint checkpoint;
  model.SaveState(&checkpoint);
  FastModel resumed(config, &scene);
  resumed.LoadState(checkpoint);
  for (FastModel* m : {&model, &resumed}) {
    while (m->step() < config.cameras.good_poses_resume_step) {
      ASSERT_TRUE(m->Step().event.empty());
      ASSERT_TRUE(all_zero(m->cameras()->params())) << "held until the resume step, step " << m->step();
    }
    while (m->step() < config.cameras.good_poses_resume_step + 20) ASSERT_TRUE(m->Step().non_finite.empty());
    EXPECT_FALSE(all_zero(m->cameras()->params())) << "refined again from the resume step";
  }
  FastModelConfig never_config = config;
  never_config.cameras.good_poses_resume_step = 0;
  FastModel held(never_config, &scene);
  held.LoadState(checkpoint);
  while (held.step() < config.cameras.good_poses_resume_step + 20) {
    ASSERT_TRUE(held.Step().event.empty());
    ASSERT_TRUE(all_zero(held.cameras()->params())) << "held to the end, step " << held.step();
  }
}

}  // namespace
}  // namespace nerf
