// The camera-refinement kernels: the corrected ray functor (identity at zero, Jets against numeric
// differences), the corrected pose and the corrections' optimiser step.
#include "nerf/cameras/camera_refinement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "nerf/core/jet_eval.h"
#include "nerf/core/test_helpers.h"

namespace nerf {
namespace {

PinholeCamera TestCamera() {
  PinholeCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 60;
  camera.cx = 31.5;
  camera.cy = 24.5;
  return camera;
}

Eigen::Matrix4d TestPose() {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.block<3, 3>(0, 0) = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.4).normalized()).toRotationMatrix();
  pose.block<3, 1>(0, 3) = Eigen::Vector3d(0.3, -0.2, 1.5);
  return pose;
}

TEST(CameraRefinement, ZeroCorrectionGivesTheCameraRay) {
  const PinholeCamera camera = TestCamera();
  const Eigen::Matrix4d pose = TestPose();
  RaySpace box;
  box.near = 2;
  box.far = 6;
  for (const RaySpace& space : {box, NdcSpaceOf(camera)}) {
    const double zero[kCameraParams] = {0, 0, 0, 0, 0, 0, 0};
    const Ray<float> corrected = CorrectedCameraRay(camera, pose, 10, 40, space, zero);
    const Ray<float> plain = CastRay<float>(CameraRay(camera, pose, 10, 40, space));
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(corrected.origin[k], plain.origin[k], 1e-6);
      EXPECT_NEAR(corrected.direction[k], plain.direction[k], 1e-6);
      EXPECT_NEAR(corrected.viewdir[k], plain.viewdir[k], 1e-6);
    }
    EXPECT_EQ(corrected.near, plain.near);
    EXPECT_EQ(corrected.far, plain.far);
  }
}

TEST(CameraRefinement, CorrectedPoseRotatesAboutTheCentreAndMovesIt) {
  const Eigen::Matrix4d pose = TestPose();
  const double p[kCameraParams] = {0.0, 0.0, 0.1, 0.01, -0.02, 0.03, 0.05};
  const Eigen::Matrix4d corrected = CorrectedPose(pose, p);
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.block<3, 3>(0, 0);
  EXPECT_LT((corrected.block<3, 3>(0, 0) - expected).norm(), 1e-12);
  EXPECT_LT((corrected.block<3, 1>(0, 3) - pose.block<3, 1>(0, 3) - Eigen::Vector3d(0.01, -0.02, 0.03)).norm(), 1e-12);
  // The ray with the correction is the ray of the corrected pose and focal length.
  RaySpace space;
  space.near = 2;
  space.far = 6;
  const Ray<float> ray = CorrectedCameraRay(TestCamera(), pose, 5, 7, space, p);
  const Ray<float> plain = CastRay<float>(CameraRay(CorrectedCamera(TestCamera(), p[6]), corrected, 5, 7, space));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(ray.origin[k], plain.origin[k], 1e-6);
    EXPECT_NEAR(ray.direction[k], plain.direction[k], 1e-6);
    EXPECT_NEAR(ray.viewdir[k], plain.viewdir[k], 1e-6);
  }
}

// d ray / d camera parameters from Jets against central numeric differences, at a non-zero
// correction, for pinhole and NDC rays.
TEST(CameraRefinement, RayJacobianMatchesNumericDifferences) {
  const PinholeCamera camera = TestCamera();
  const Eigen::Matrix4d pose = TestPose();
  RaySpace box;
  box.near = 2;
  box.far = 6;
  const std::vector<double> p = {0.01, -0.02, 0.015, 0.02, 0.01, -0.03, 0.04};
  for (const RaySpace& space : {box, NdcSpaceOf(camera)}) {
    ExpectJetMatchesNumericDiff<kCameraParams, kCorrectedRayOutputs>(CorrectedRayFunctor{camera, pose, 12, 33, space},
                                                                     p, 1e-6);
  }
}

// The gauge: after a step the corrections' mean rotation and translation are zero.
TEST(CameraRefinement, StepKeepsTheMeanCorrectionAtZero) {
  CameraCorrections corrections(3, CameraRefinementOptions{});
  corrections.ZeroGradient();
  const double g0[kCameraParams] = {1, 2, 3, 4, 5, 6, 1}, g1[kCameraParams] = {-1, 0.5, 2, 0, 1, -2, 1};
  corrections.AddGradient(0, g0);
  corrections.AddGradient(1, g1);
  ASSERT_TRUE(corrections.Step(1.0, 3 * CameraRefinementOptions{}.rays_per_camera));
  for (int i = 0; i < 6; ++i) {
    double mean = 0;
    for (int k = 0; k < 3; ++k) mean += corrections.params()[6 * k + i];
    EXPECT_NEAR(mean, 0.0, 1e-7) << "component " << i;
  }
  EXPECT_NE(corrections.params()[0], 0.0f);
  EXPECT_LT(corrections.focal_log_scale(), 0.0);  // a positive gradient lowers it
}

// The corrections step once their summed gradient holds rays_per_camera rays per camera, and that
// step is the one Adam step on the sum.
TEST(CameraRefinement, StepsOnTheGradientSummedUntilEnoughRaysPerCamera) {
  CameraRefinementOptions options;
  options.rays_per_camera = 100;
  options.warmup_updates = 0;
  CameraCorrections summed(2, options), once(2, options);
  const double g0[kCameraParams] = {1, -2, 3, 0.5, 5, -6, 1}, g1[kCameraParams] = {-3, 0.5, 2, 1, 1, -2, 2};
  summed.ZeroGradient();
  summed.AddGradient(0, g0);
  EXPECT_FALSE(summed.Step(0.5, 150));  // 150 of the 200 rays: no step yet
  for (float p : summed.params()) EXPECT_EQ(p, 0.0f);
  summed.ZeroGradient();
  summed.AddGradient(1, g1);
  EXPECT_TRUE(summed.Step(0.5, 50));
  once.ZeroGradient();
  once.AddGradient(0, g0);
  once.AddGradient(1, g1);
  EXPECT_TRUE(once.Step(0.5, 200));
  for (size_t i = 0; i < once.params().size(); ++i) EXPECT_FLOAT_EQ(summed.params()[i], once.params()[i]) << i;
  EXPECT_NE(once.params()[0], 0.0f);
  EXPECT_NEAR(once.LearningRate(0.5), options.learning_rate * std::sqrt(options.final_lr_factor), 1e-12);
}

// The step ramps up linearly over the first warmup_updates Adam steps, then follows the decay alone.
TEST(CameraRefinement, StepRampsUpOverTheWarmUp) {
  CameraRefinementOptions options;
  options.rays_per_camera = 1;
  options.warmup_updates = 4;
  CameraCorrections cameras(1, options);
  const double g[kCameraParams] = {1, 0, 0, 0, 0, 0, 0};
  const double full = options.learning_rate;
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(cameras.LearningRate(0), full * std::min(1.0, (k + 1) / 4.0), 1e-15) << k;
    const float before = cameras.params()[0];
    cameras.ZeroGradient();
    cameras.AddGradient(0, g);
    ASSERT_TRUE(cameras.Step(0, 1));
    // A constant gradient: Adam's bias-corrected step is the step size itself.
    EXPECT_NEAR(before - cameras.params()[0], full * std::min(1.0, (k + 1) / 4.0), 1e-7) << k;
  }
}

// The focal scale steps focal_lr_factor times as far as Adam's step; the poses step as before.
TEST(CameraRefinement, FocalStepsAFractionOfThePoses) {
  CameraRefinementOptions full, tenth;
  full.focal_lr_factor = 1;
  tenth.focal_lr_factor = 0.1;
  full.warmup_updates = tenth.warmup_updates = 0;
  CameraCorrections a(2, full), b(2, tenth);
  const double g0[kCameraParams] = {1, -2, 3, 0.5, 5, -6, 1}, g1[kCameraParams] = {-3, 0.5, 2, 1, 1, -2, 2};
  for (CameraCorrections* c : {&a, &b}) {
    c->ZeroGradient();
    c->AddGradient(0, g0);
    c->AddGradient(1, g1);
    ASSERT_TRUE(c->Step(0.0, 1000));
  }
  EXPECT_NEAR(a.focal_log_scale(), -full.learning_rate, 1e-9);  // Adam's first step: lr against the sign
  EXPECT_NEAR(b.focal_log_scale(), 0.1 * a.focal_log_scale(), 1e-9);
  for (size_t i = 0; i + 1 < a.params().size(); ++i) EXPECT_EQ(a.params()[i], b.params()[i]) << i;
}

// The centres step translation_lr_factor times as far as Adam's step (the gauge projection after
// it is linear, so the projected step scales alike); rotations and focal as before.
TEST(CameraRefinement, CentresStepAFractionOfTheRotations) {
  CameraRefinementOptions full, half;
  half.translation_lr_factor = 0.5;
  full.warmup_updates = half.warmup_updates = 0;
  CameraCorrections a(2, full), b(2, half);
  const double g0[kCameraParams] = {1, -2, 3, 0.5, 5, -6, 1}, g1[kCameraParams] = {-3, 0.5, 2, -1, 1, 2, 2};
  for (CameraCorrections* c : {&a, &b}) {
    c->ZeroGradient();
    c->AddGradient(0, g0);
    c->AddGradient(1, g1);
    ASSERT_TRUE(c->Step(0.0, 1000));
  }
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(a.params()[6 * k + i], b.params()[6 * k + i]) << k << " " << i;
      EXPECT_NEAR(b.params()[6 * k + 3 + i], 0.5 * a.params()[6 * k + 3 + i], 1e-9) << k << " " << i;
    }
  }
  EXPECT_NEAR(std::abs(a.params()[3]), full.learning_rate, 1e-9);  // moved: (-lr, 0, lr) after the gauge
  EXPECT_EQ(a.focal_log_scale(), b.focal_log_scale());
}

TEST(CameraRefinement, CoarseToFineOpensTheLevelsInTurn) {
  EXPECT_TRUE(CoarseToFineWeights(4, 0.2, 0.0).empty());  // off
  EXPECT_TRUE(CoarseToFineWeights(4, 0.5, 0.5).empty());  // all open at the end
  const std::vector<float> start = CoarseToFineWeights(4, 0.0, 0.5);
  EXPECT_EQ(start, (std::vector<float>{1, 0, 0, 0}));
  // alpha = 3 * 0.25 / 0.5 = 1.5: level 1 open, level 2 half open (cos(pi / 2) = 0), level 3 shut.
  const std::vector<float> middle = CoarseToFineWeights(4, 0.25, 0.5);
  ASSERT_EQ(middle.size(), 4u);
  EXPECT_FLOAT_EQ(middle[0], 1.0f);
  EXPECT_FLOAT_EQ(middle[1], 1.0f);
  EXPECT_NEAR(middle[2], 0.5f, 1e-6);
  EXPECT_FLOAT_EQ(middle[3], 0.0f);
}

// A checkpoint taken while the gradient is still being summed: corrections restored from it (the
// parameters, moments and update state through a checkpoint) take the same next step
// as the uninterrupted ones.
TEST(CameraRefinement, UpdateStateResumesASumInProgress) {
  CameraRefinementOptions options;
  options.rays_per_camera = 100;
  CameraCorrections running(2, options);
  const double g0[kCameraParams] = {1, -2, 3, 0.5, 5, -6, 1}, g1[kCameraParams] = {-3, 0.5, 2, 1, 1, -2, 2};
  running.ZeroGradient();
  running.AddGradient(0, g0);
  ASSERT_TRUE(running.Step(0.2, 200));  // one Adam step taken
  running.ZeroGradient();
  running.AddGradient(1, g1);
  ASSERT_FALSE(running.Step(0.3, 120));  // 120 rays summed, no step
  Checkpoint checkpoint;
  running.SaveState("cameras", &checkpoint);

  CameraCorrections resumed(2, options);
  resumed.LoadState(checkpoint, "cameras");
  EXPECT_EQ(resumed.params(), running.params());
  EXPECT_EQ(resumed.adam().step(), 1);
  for (CameraCorrections* c : {&running, &resumed}) {
    c->ZeroGradient();
    c->AddGradient(0, g1);
    EXPECT_TRUE(c->Step(0.4, 80));  // 120 + 80 rays: the second step
  }
  EXPECT_EQ(resumed.adam().step(), 2);
  for (size_t i = 0; i < running.params().size(); ++i) EXPECT_EQ(resumed.params()[i], running.params()[i]) << i;
}

}  // namespace
}  // namespace nerf
