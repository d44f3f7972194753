// Camera refinement: a small correction per training camera and one shared focal scale, learned
// with the field by gradient descent (as instant-ngp and nerfstudio refine cameras; BARF's
// evaluation protocol for held-out cameras).
//
// Parameters of one camera (kCameraParams = 7, the block the ray functor takes):
//   omega (3): axis-angle rotation about the camera centre, in the world frame
//   tau (3):   translation of the camera centre, in world (normalised scene) units
//   phi (1):   log focal scale, shared by all cameras:  fx' = fx exp(phi), fy' = fy exp(phi)
//   world_from_cam' = [exp(omega) R | c + tau]
// Stored flat: [omega_0, tau_0, omega_1, tau_1, ..., phi] (6 per camera, then phi).
//
// Derivatives: the ray a pixel gets from its camera (pixel -> camera ray -> world ray, then NDC
// where the scene uses it, and the spherical harmonics of its view direction) is one templated
// functor, CorrectedRayFunctor; d ray / d camera parameters come from evaluating it on
// ceres::Jet. The rest of the chain (d loss / d sample positions and view directions) comes from
// the field's reverse pass.
//
// Gauge: moving every camera by the same rigid motion (and the field with them) changes nothing
// the photos see, so after each update the corrections' mean rotation vector and mean translation
// are projected to zero. This fixes the global rigid motion to first order; what is left of the
// scene's frame follows the input poses on average.
#ifndef NERF_CAMERAS_CAMERA_REFINEMENT_H_
#define NERF_CAMERAS_CAMERA_REFINEMENT_H_

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "datasets/scene.h"
#include "nerf/cameras/rays.h"
#include "nerf/core/kernels.h"
#include "nerf/core/options.h"
#include "nerf/encodings/spherical_harmonics.h"
#include "nerf/optim/adam.h"

namespace nerf {

constexpr int kCameraParams = 7;  // omega (3), tau (3), phi (1)
// The functor's outputs: ray origin (3) and direction (3) in ray space, SH of the view direction.
constexpr int kCorrectedRayOutputs = 6 + SphericalHarmonics4::kOutputs;

// Pixel (i, j) of `camera` at `world_from_cam`, corrected by p[kCameraParams]: the ray exactly as
// CameraRay makes it (through the pixel centre; NDC where space.ndc), with out = [origin (3),
// direction (3), SH4(viewdir) (16)]. With p = 0 it is CameraRay's ray.
struct CorrectedRayFunctor {
  const PinholeCamera& camera;
  const Eigen::Matrix4d& world_from_cam;
  double i, j;
  const RaySpace& space;

  template <typename T>
  void operator()(const T* p, T* out) const {
    using std::exp;
    using std::sqrt;
    const T focal_scale = exp(p[6]);
    const T dir_cam[3] = {T((i + 0.5 - camera.cx) / camera.fx) / focal_scale,
                          T(-(j + 0.5 - camera.cy) / camera.fy) / focal_scale, T(-1.0)};
    T dir_world[3];
    for (int r = 0; r < 3; ++r) {
      dir_world[r] = T(world_from_cam(r, 0)) * dir_cam[0] + T(world_from_cam(r, 1)) * dir_cam[1] +
                     T(world_from_cam(r, 2)) * dir_cam[2];
    }
    T ray[6];
    ceres::AngleAxisRotatePoint(p, dir_world, ray + 3);
    for (int k = 0; k < 3; ++k) ray[k] = T(world_from_cam(k, 3)) + p[3 + k];
    const T norm = sqrt(ray[3] * ray[3] + ray[4] * ray[4] + ray[5] * ray[5]);
    const T viewdir[3] = {ray[3] / norm, ray[4] / norm, ray[5] / norm};
    if (space.ndc) {
      NdcRay{space.ndc_width, space.ndc_height, space.ndc_fx, space.ndc_fy, space.ndc_near}(ray, out);
    } else {
      for (int k = 0; k < 6; ++k) out[k] = ray[k];
    }
    SphericalHarmonics4()(viewdir, out + 6);
  }
};

// The ray (float, as training marches it) of pixel (i, j) with correction p.
Ray<float> CorrectedCameraRay(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam, double i, double j,
                              const RaySpace& space, const double* p);

// The corrected pose: [exp(omega) R | c + tau] (p: the camera's 7 parameters; phi is not part of
// the pose).
Eigen::Matrix4d CorrectedPose(const Eigen::Matrix4d& world_from_cam, const double* p);

// The corrected intrinsics: focal lengths times exp(phi).
PinholeCamera CorrectedCamera(const PinholeCamera& camera, double phi);

struct CameraRefinementOptions {
  double learning_rate = 1e-3;  // Adam's step on the corrections (radians, scene units, log focal)
  // The step falls exponentially with the run's progress (its fraction of the time or step
  // budget) to this fraction of learning_rate at the end, as BARF's and nerfstudio's camera
  // schedules do: Adam moves the corrections by about the step size even where their gradient is
  // only noise, so a camera that is already right wanders by an amount that grows with the step.
  double final_lr_factor = 0.01;
  // The step ramps up linearly over the corrections' first warmup_updates Adam steps. Adam's first
  // steps move every parameter by about the full step whatever its gradient (the moments are one
  // sample old): lego's exact cameras were 0.055 deg off 25 steps after start_step and 0.034-0.042
  // at step 500 without a ramp, 0.016-0.019 at step 500 with it (docs/EVIDENCE.md). 0: no ramp.
  int warmup_updates = 100;
  // Corrections are held at zero for the first steps, while the field is still fog and its
  // gradients with respect to the cameras mean nothing.
  int start_step = 300;
  bool refine_focal = true;
  // The focal scale's step, as a fraction of the poses'. It is one parameter whose gradient sums
  // every ray of every camera, and it trades against a move of all cameras along their view axes
  // (zoom against dolly), which the images barely tell apart; Adam, which normalises the step,
  // would walk it along that weak direction at the poses' full step (lego's exact focal drifted by
  // 0.07 % at 1, docs/EVIDENCE.md).
  double focal_lr_factor = 0.1;
  // The centres' step (tau), as a fraction of Adam's. Along the view axis a centre is barely told
  // by forward-facing photos, so Adam, which normalises the step, walks it there on the gradient's
  // noise at about the full step.
  double translation_lr_factor = 1;
  // The cameras' gradient is taken on at most this many of a step's rays (they come in random
  // order, so the first ones are a uniform sample): six parameters per camera need far fewer rays
  // than the field, and the reverse pass to positions costs about one more hash encoding per sample.
  int max_rays = 4096;
  // The corrections take an Adam step once their gradient has summed at least this many rays per
  // camera (over as many training steps as that takes). With many cameras and few rays a step,
  // one step's gradient of a camera is mostly noise, and Adam, which normalises the step, would
  // move an exact camera by about the step size each time.
  int rays_per_camera = 200;
  // Coarse-to-fine (BARF): while the cameras are refined, the hash grid's levels open one after
  // another, from the coarsest, until this fraction of the run; until then the field is smoother
  // than it will be, so that the cameras align on coarse structure first. 0: off.
  double coarse_to_fine_end = 0;
  // The field starts over once, when the cameras' mean rotation correction has passed this many
  // degrees and settled (grown by under 5 % in 100 steps): what the field learned on the poses the
  // cameras started from is inconsistent with those they reached, and it is slower to unlearn than
  // to learn afresh (docs/EVIDENCE.md). The new field trains on the corrected rays from its first
  // step, and the cameras go on being refined from its start_step on: at the restart they are still
  // about 0.1 deg from where they end. Good poses move far less (0.01-0.05 deg on lego, fern and
  // bonsai), so they never restart it. 0: never.
  double restart_field_deg = 0.25;
  // No restart after this fraction of the run: too little of it would be left to learn the field.
  double restart_before = 0.5;
  // Good poses are told from poor ones by how far refinement has moved them at good_poses_check_step:
  // a mean rotation correction under good_poses_deg there is taken for good poses, and their
  // corrections are zeroed and held at zero (with a new optimiser) for the rest of the run, or until
  // good_poses_resume_step if that is not 0.
  // Refined from the start, good cameras drift along a deformation that the young field follows
  // and then keeps (lego's exact cameras cost it 0.4 dB; refined from step 1500 on, 0.04-0.2 and
  // a tenth of the steps); poor ones must move from the start (perturbed fern's travel 1 deg by step
  // 900, 0.5 deg by step 500). By step 500 lego's exact cameras had moved 0.016-0.017 deg and
  // bonsai's COLMAP poses 0.015; fern's and bonsai's end their runs 0.01-0.05 deg from where they
  // started, and refining them gained nothing on held-out views. The earlier the check, the fewer
  // steps good poses spend refined (a step with camera gradients is ~10 % slower): at step 1000
  // lego lost 0.15 dB to refinement, at step 500 nothing (docs/EVIDENCE.md). A check step of 0,
  // or one not after start_step, turns it off; so does a field restart before it.
  int good_poses_check_step = 500;
  double good_poses_deg = 0.1;
  int good_poses_resume_step = 0;
  void Check() const;  // throws InputError naming the option
};

// Keys, ranges and help (nerf/core/options.h).
template <typename V>
void VisitOptions(V& v, CameraRefinementOptions* c) {
  v.Number("learning_rate", &c->learning_rate, 1e-9, 1, "Adam's step on the camera corrections at the start");
  v.Number("final_lr_factor", &c->final_lr_factor, 1e-9, 1,
           "the step falls exponentially with the run's progress to this fraction of learning_rate");
  v.Number("warmup_updates", &c->warmup_updates, 0, 1e9,
           "the step ramps up linearly over the corrections' first this many Adam steps");
  v.Number("start_step", &c->start_step, 0, 1e9, "corrections stay zero before this training step");
  v.Flag("refine_focal", &c->refine_focal, "also learn one focal-length scale shared by all cameras");
  v.Number("focal_lr_factor", &c->focal_lr_factor, 0, 1, "the focal scale's step as a fraction of the poses'");
  v.Number("translation_lr_factor", &c->translation_lr_factor, 0, 1,
           "the camera centres' step as a fraction of the rotations'");
  v.Number("max_rays", &c->max_rays, 1, 1 << 22, "rays of a step that the cameras' gradient is taken on");
  v.Number("rays_per_camera", &c->rays_per_camera, 1, 1 << 22,
           "the corrections step once their summed gradient holds this many rays per camera");
  v.Number("coarse_to_fine_end", &c->coarse_to_fine_end, 0, 1,
           "the hash levels open from the coarsest until this fraction of the run (0: all open from the start)");
  v.Number("restart_field_deg", &c->restart_field_deg, 0, 180,
           "the field starts over once the cameras' mean rotation correction passes this and settles (0: never)");
  v.Number("restart_before", &c->restart_before, 0, 1, "no field restart after this fraction of the run");
  v.Number("good_poses_check_step", &c->good_poses_check_step, 0, 1e9,
           "at this step, corrections under good_poses_deg are zeroed and held (0: no check)");
  v.Number("good_poses_deg", &c->good_poses_deg, 0, 180,
           "a mean rotation correction under this at the check is taken for good poses");
  v.Number("good_poses_resume_step", &c->good_poses_resume_step, 0, 1e9,
           "good poses' corrections are refined again from this training step (0: never)");
}

// The corrections of a set of cameras and their optimiser; the parameters live in one flat
// buffer, as the field's do.
class CameraCorrections {
 public:
  CameraCorrections(int n_cameras, const CameraRefinementOptions& options);

  int n_cameras() const { return n_cameras_; }
  size_t n_params() const { return params_.size(); }
  // The 7 parameters of camera k (omega, tau, phi), as CorrectedRayFunctor takes them.
  void CameraParams(int k, double* p) const;
  double focal_log_scale() const { return params_.back(); }

  // Clears the gradient buffer; AddGradient adds d loss / d p (7 values) of camera k.
  void ZeroGradient();
  void AddGradient(int k, const double* d_p);
  // d L / d params, all cameras at once (n_params values, in the layout of params()).
  void AddFlatGradient(const double* d_params);
  bool GradientIsFinite() const;
  // Adds the gradient (of `rays` rays) to the update's sum; once that sum holds rays_per_camera
  // rays per camera, one Adam step on it at LearningRate(progress) (progress: the run's fraction
  // done, in [0, 1]), the focal scale's move cut to focal_lr_factor of Adam's, then the gauge
  // projection (see the top of this file) when there is more than one camera. Returns whether it
  // stepped.
  bool Step(double progress, int rays);
  // Corrections, their update's sum and the optimiser back to those of new corrections.
  void Reset();
  // Adam's next step on the corrections at that progress: learning_rate * final_lr_factor^progress,
  // times the warm-up's ramp.
  double LearningRate(double progress) const;
  // In a checkpoint, under `prefix`: the corrections with their Adam state (SaveOptimisedBlock),
  // and the update's sum so far, PREFIX.update_rays (integer) and PREFIX.update_gradient (a tensor
  // of n_params()), so that a resumed run steps as the uninterrupted one would.
  void SaveState(const std::string& prefix, Checkpoint* checkpoint) const;
  void LoadState(const Checkpoint& checkpoint, const std::string& prefix);
  // Version 1 and 2 files held the update state as kUpdateStateHeader + n_params() floats: Adam's
  // step count, the update's rays, then its gradient.
  static constexpr size_t kUpdateStateHeader = 2;
  void LoadLegacyUpdateState(const float* in);

  const std::vector<double>& gradient() const { return grads_; }  // as accumulated since ZeroGradient
  const std::vector<float>& params() const { return params_; }
  std::vector<float>& params() { return params_; }
  Adam& adam() { return adam_; }
  const Adam& adam() const { return adam_; }

 private:
  int n_cameras_;
  CameraRefinementOptions options_;
  std::vector<float> params_;
  std::vector<double> grads_;
  std::vector<double> update_grads_;  // the gradients summed since the last Adam step
  long long update_rays_ = 0;         // and the rays they came from
  std::vector<float> grads_float_;
  std::vector<float> tau_before_;  // the centres before an Adam step, for translation_lr_factor
  Adam adam_;
};

// Coarse-to-fine weights of `levels` hash levels at `progress` (the run's fraction done), opening
// until `end`: level 0 always 1, level l (1 - cos(pi clamp(alpha - l + 1, 0, 1))) / 2 with alpha =
// (levels - 1) progress / end, as BARF's; empty once every weight is 1 (or with end 0).
std::vector<float> CoarseToFineWeights(int levels, double progress, double end);

// One line for logs: the corrections' mean rotation (degrees) and translation, and the focal scale.
std::string DescribeCorrections(const CameraCorrections& corrections);
// The mean over the cameras of their rotation corrections' angles, in degrees.
double MeanRotationCorrectionDeg(const CameraCorrections& corrections);

}  // namespace nerf

#endif  // NERF_CAMERAS_CAMERA_REFINEMENT_H_
