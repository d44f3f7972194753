// The fast model's camera optimiser on its own: its rays, its schedule (the good-poses hold and the
// field restart), and its checkpoint state. Its gradient is checked through whole training steps
// in camera_gradient_test.cc.
#include "nerf/models/fast/camera_refiner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "datasets/blender_loader.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {

const PreparedScene& EmbeddedLego() {
  static const PreparedScene scene =
      PrepareScene(LoadBlenderScene(EmbeddedDataDir() + "/lego_small", BlenderOptions{}), {});
  return scene;
}

// How far ray a's origin lies from ray b's.
double OriginDistance(const Ray<float>& a, const Ray<float>& b) {
  double sum = 0;
  for (int k = 0; k < 3; ++k) sum += (a.origin[k] - b.origin[k]) * (a.origin[k] - b.origin[k]);
  return std::sqrt(sum);
}

bool AllZero(const std::vector<float>& values) {
  return std::all_of(values.begin(), values.end(), [](float x) { return x == 0.0f; });
}

TEST(FastCameraRefiner, RefinesTheTrainingViewsOnly) {
  const PreparedScene& scene = EmbeddedLego();
  const std::vector<int> slots = FastCameraRefiner::TrainingViewSlots(scene);
  const std::vector<int> train = scene.ViewsInSplit(Split::kTrain);
  ASSERT_LT(train.size(), scene.views.size()) << "the embedded scene has held-out views";
  const FastCameraRefiner refiner(CameraRefinementOptions{}, &scene, slots);
  EXPECT_EQ(refiner.corrections().n_cameras(), static_cast<int>(train.size()));
  for (size_t v = 0; v < scene.views.size(); ++v) {
    const bool trained = std::find(train.begin(), train.end(), static_cast<int>(v)) != train.end();
    EXPECT_EQ(refiner.slot_of_view(static_cast<int>(v)) >= 0, trained) << scene.views[v].name;
  }
  EXPECT_THROW(FastCameraRefiner(CameraRefinementOptions{}, &scene, {0}), InputError) << "one slot per view";
}

TEST(FastCameraRefiner, RaysMoveWithTheirOwnCameraOnly) {
  const PreparedScene& scene = EmbeddedLego();
  FastCameraRefiner refiner(CameraRefinementOptions{}, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  const int view0 = scene.ViewsInSplit(Split::kTrain)[0], view1 = scene.ViewsInSplit(Split::kTrain)[1];
  const int held_out = scene.ViewsInSplit(Split::kTest)[0];
  RayBatch batch;
  ResizeRayBatch(3, &batch);
  FillRay(scene, 0, 0, view0, 3, 5, &batch);
  FillRay(scene, 1, 1, view1, 7, 2, &batch);
  FillRay(scene, 2, 2, held_out, 4, 4, &batch);
  const RayBatch cast = batch;
  refiner.CorrectRays(&batch);  // zero corrections: the rays as the cameras cast them
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(batch.rays[r].origin[k], cast.rays[r].origin[k], 1e-5) << r;
      EXPECT_NEAR(batch.rays[r].direction[k], cast.rays[r].direction[k], 1e-5) << r;
    }
  }
  refiner.corrections().params()[6 * refiner.slot_of_view(view0) + 3] = 0.1f;  // a move of view0's centre
  batch = cast;
  refiner.CorrectRays(&batch);
  EXPECT_GT(OriginDistance(batch.rays[0], cast.rays[0]), 1e-3) << "its own camera moved";
  EXPECT_NEAR(OriginDistance(batch.rays[1], cast.rays[1]), 0, 1e-5) << "another camera";
  EXPECT_EQ(OriginDistance(batch.rays[2], cast.rays[2]), 0) << "a held-out view is never corrected";
}

TEST(FastCameraRefiner, GoodPosesAreZeroedAndHeldFromTheCheck) {
  const PreparedScene& scene = EmbeddedLego();
  CameraRefinementOptions options;
  options.start_step = 10;
  options.good_poses_check_step = 20;
  options.good_poses_deg = 0.1;
  options.restart_field_deg = 0;
  FastCameraRefiner refiner(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  EXPECT_FALSE(refiner.RefinesAt(9));
  EXPECT_TRUE(refiner.RefinesAt(10));
  refiner.corrections().params()[0] = 1e-4f;
  std::string event;
  EXPECT_EQ(refiner.Settle(19, 0.1, 0.05, &event), FastCameraRefiner::Settling::kNone);
  EXPECT_EQ(refiner.Settle(20, 0.1, 0.05, &event), FastCameraRefiner::Settling::kHeldForGoodPoses);
  EXPECT_NE(event.find("taken for good poses"), std::string::npos) << event;
  EXPECT_TRUE(AllZero(refiner.corrections().params()));
  EXPECT_FALSE(refiner.RefinesAt(21));
  EXPECT_FALSE(refiner.CorrectsRaysAt(1000)) << "held for the rest of the run";

  options.good_poses_resume_step = 40;
  FastCameraRefiner resuming(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  EXPECT_EQ(resuming.Settle(20, 0.1, 0.05, &event), FastCameraRefiner::Settling::kHeldForGoodPoses);
  EXPECT_FALSE(resuming.RefinesAt(39));
  EXPECT_TRUE(resuming.RefinesAt(40));

  FastCameraRefiner poor(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  EXPECT_EQ(poor.Settle(20, 0.1, 0.5, &event), FastCameraRefiner::Settling::kNone) << "moved too far for good poses";
  EXPECT_TRUE(poor.RefinesAt(21));
}

TEST(FastCameraRefiner, TheFieldStartsOverOnceWhenTheCorrectionsHaveSettled) {
  const PreparedScene& scene = EmbeddedLego();
  CameraRefinementOptions options;
  options.good_poses_check_step = 0;
  options.restart_field_deg = 0.25;
  options.restart_before = 0.5;
  FastCameraRefiner refiner(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  std::string event;
  EXPECT_EQ(refiner.Settle(100, 0.10, 0.20, &event), FastCameraRefiner::Settling::kNone) << "under restart_field_deg";
  EXPECT_EQ(refiner.Settle(200, 0.15, 0.40, &event), FastCameraRefiner::Settling::kNone) << "still moving";
  EXPECT_EQ(refiner.Settle(250, 0.17, 0.41, &event), FastCameraRefiner::Settling::kNone) << "between windows";
  EXPECT_EQ(refiner.Settle(300, 0.20, 0.41, &event), FastCameraRefiner::Settling::kRestartField);
  EXPECT_NE(event.find("the field starts over"), std::string::npos) << event;
  EXPECT_EQ(refiner.steps_before_restart(), 300);
  EXPECT_TRUE(refiner.CorrectsRaysAt(0)) << "the new field learns on the corrected cameras from its first step";
  EXPECT_FALSE(refiner.RefinesAt(options.start_step - 1));
  EXPECT_DOUBLE_EQ(refiner.FieldProgress(0.2), 0.0);
  EXPECT_DOUBLE_EQ(refiner.FieldProgress(0.6), 0.5);
  EXPECT_DOUBLE_EQ(refiner.FieldProgress(1.0), 1.0);
  EXPECT_EQ(refiner.Settle(400, 0.30, 0.41, &event), FastCameraRefiner::Settling::kNone) << "once only";
  EXPECT_NE(refiner.Describe().find("field started over at step 300 (20% of the run)"), std::string::npos)
      << refiner.Describe();

  FastCameraRefiner late(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  EXPECT_EQ(late.Settle(1000, 0.55, 0.41, &event), FastCameraRefiner::Settling::kNone);
  EXPECT_EQ(late.Settle(1100, 0.60, 0.41, &event), FastCameraRefiner::Settling::kNone) << "after restart_before";
}

TEST(FastCameraRefiner, ItsStateTravelsInTheCheckpoint) {
  const PreparedScene& scene = EmbeddedLego();
  CameraRefinementOptions options;
  options.good_poses_check_step = 0;
  FastCameraRefiner refiner(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  std::string event;
  refiner.Settle(100, 0.1, 0.3, &event);
  ASSERT_EQ(refiner.Settle(200, 0.2, 0.3, &event), FastCameraRefiner::Settling::kRestartField);
  refiner.corrections().params()[4] = 0.25f;
  Checkpoint checkpoint;
  checkpoint.SetInteger(Checkpoint::kStepKey, 500);
  refiner.SaveState(&checkpoint);
  EXPECT_EQ(checkpoint.Integer("cameras.steps_before_restart"), 200);
  EXPECT_EQ(checkpoint.Tensor("cameras.params").size(), refiner.corrections().n_params());

  FastCameraRefiner loaded(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  loaded.LoadState(checkpoint);
  EXPECT_EQ(loaded.steps_before_restart(), 200);
  EXPECT_EQ(loaded.FieldProgress(0.6), refiner.FieldProgress(0.6));
  EXPECT_EQ(loaded.corrections().params(), refiner.corrections().params());
  EXPECT_EQ(loaded.Describe(), refiner.Describe());

  Checkpoint missing = checkpoint;
  missing.RemovePrefix("cameras.restart_progress");
  EXPECT_THROW(loaded.LoadState(missing), InputError) << "a value of today's file is missing";
  checkpoint.SetInteger(Checkpoint::kStepKey, 100);  // before the restart it records
  EXPECT_THROW(loaded.LoadState(checkpoint), InputError);
}

// Version 1 and 2 files: the corrections' block in the legacy parameter list, and the update and
// restart state (or less, in older files) in the legacy model state.
TEST(FastCameraRefiner, ReadsTheStateOfOlderFiles) {
  const PreparedScene& scene = EmbeddedLego();
  CameraRefinementOptions options;
  options.good_poses_check_step = 0;
  FastCameraRefiner refiner(options, &scene, FastCameraRefiner::TrainingViewSlots(scene));
  const size_t n = refiner.corrections().n_params(), field = 3;
  std::vector<float> params(field + n, 0.0f);
  params[field + 4] = 0.25f;
  Checkpoint legacy;
  legacy.SetInteger(Checkpoint::kStepKey, 500);
  for (const char* key :
       {Checkpoint::LegacyKeys::kParams, Checkpoint::LegacyKeys::kAdamM, Checkpoint::LegacyKeys::kAdamV}) {
    legacy.SetTensor(key, params.data(), params.size());
  }
  std::vector<float> state = {40.0f, 10.0f};  // Adam's step, the update's rays
  state.resize(CameraCorrections::kUpdateStateHeader + n, 0.0f);
  for (float v : {200.0f, 0.2f, 0.3f}) state.push_back(v);  // the restart's
  ASSERT_EQ(state.size(), refiner.LegacyStateSize());

  refiner.LoadLegacyState(legacy, field, state.data(), state.size());
  EXPECT_EQ(refiner.corrections().params()[4], 0.25f);
  EXPECT_EQ(refiner.corrections().adam().step(), 40);
  EXPECT_EQ(refiner.steps_before_restart(), 200);
  refiner.LoadLegacyState(legacy, field, state.data(), state.size() - 3);
  EXPECT_EQ(refiner.steps_before_restart(), 0) << "written before field restarts";
  refiner.LoadLegacyState(legacy, field, nullptr, 0);
  EXPECT_EQ(refiner.corrections().adam().step(), 500 - options.start_step) << "estimated";
  EXPECT_FALSE(refiner.IsLegacyStateSize(5));
  EXPECT_THROW(refiner.LoadLegacyState(legacy, field, state.data(), 5), InputError);
}

}  // namespace
}  // namespace nerf
