// The fast model's camera optimiser, one of its parts (nerf/models/fast/fast_model.h): the
// corrections of the refined views' cameras (nerf/cameras/camera_refinement.h), and the schedule
// around them.
//
//   forward:  CorrectRays   the step's rays from their views' corrected cameras
//   backward: Backward      d L / d hash features -> d L / d sample positions -> d L / d rays
//                           (with d L / d SH(view direction)) -> d L / d camera parameters
//   schedule: RefinesAt, Settle: when the corrections are refined, when the field starts over on
//             them (CameraRefinementOptions::restart_field_deg), and when they are taken for good
//             poses, zeroed and held (good_poses_check_step).
//
// The schedule counts the field's steps (the model's Adam steps, which start again from 0 when the
// field does); the run's progress is the fraction of the training budget spent.
#ifndef NERF_MODELS_FAST_CAMERA_REFINER_H_
#define NERF_MODELS_FAST_CAMERA_REFINER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "nerf/cameras/camera_refinement.h"
#include "nerf/cameras/ray_batch.h"
#include "nerf/core/checkpoint.h"
#include "nerf/encodings/hash_grid.h"
#include "nerf/models/fast/fast_loss.h"
#include "nerf/models/model.h"
#include "nerf/rendering/ray_marching.h"

namespace nerf {

class FastCameraRefiner {
 public:
  // What Settle decided after a step that refined the cameras.
  enum class Settling {
    kNone,
    kRestartField,     // the corrections moved far and settled: the field starts over on them
    kHeldForGoodPoses  // they barely moved by the check: zeroed and held from now on
  };

  // Corrections for the views whose slot_of_view is >= 0 (slots 0..n-1; -1: the view's camera is
  // used as it is). `scene` must outlive the refiner.
  FastCameraRefiner(const CameraRefinementOptions& options, const PreparedScene* scene, std::vector<int> slot_of_view);
  // One slot per training view, in the scene's order.
  static std::vector<int> TrainingViewSlots(const PreparedScene& scene);

  const CameraCorrections& corrections() const { return corrections_; }
  CameraCorrections& corrections() { return corrections_; }
  // The view's slot in corrections(), -1 where it is not refined.
  int slot_of_view(int view) const { return slot_of_view_[view]; }

  // forward: rays [0, batch->rays.size()) from their views' corrected cameras.
  void CorrectRays(RayBatch* batch) const;
  // backward, on the first n_rays rays of the step (the caller caps them at max_rays): d L / d the
  // camera parameters into corrections()'s gradient, from d L / d the grid's output (d_features,
  // output_dims per sample) and d L / d SH(view direction) (d_sh, SphericalHarmonics4::kOutputs per
  // ray). False when that gradient is not finite.
  bool Backward(const RayBatch& batch, const FastSamples& samples, int n_rays, const SamplingBox& box,
                const HashGrid& grid, const float* grid_params, const float* d_features, const float* d_sh);

  // Whether the step at the field's step `field_step` refines the corrections: from start_step on,
  // except while they are held for good poses.
  bool RefinesAt(int64_t field_step) const;
  // Whether that step's rays go through the corrections: while they are refined, and always after a
  // field restart (the new field learns on the corrected cameras from its first step).
  bool CorrectsRaysAt(int64_t field_step) const { return RefinesAt(field_step) || steps_before_restart_ > 0; }
  // After a step that refined the corrections (field_step: the field's steps taken, that one
  // included): applies the restart and good-poses policies. kRestartField records the restart (the
  // caller starts the field over); kHeldForGoodPoses zeroes the corrections and holds them. *event
  // says what happened, for the step's stats.
  Settling Settle(int64_t field_step, double run_progress, double correction_deg, std::string* event);
  // The field's learning-rate progress: the run's, or after a restart the fraction of what was left
  // at the restart, so that the restarted field gets its whole schedule in that time.
  double FieldProgress(double run_progress) const;
  // Training steps before the field started over; 0 if it has not.
  int64_t steps_before_restart() const { return steps_before_restart_; }
  // The corrections and, after a restart, when it happened; for FastModel::Describe.
  std::string Describe() const;

  // Checkpoint values, under "cameras.": the corrections with their Adam and update state
  // (CameraCorrections::SaveState), and the restart's: steps_before_restart (integer),
  // restart_progress and restart_correction_deg (reals). LoadState throws InputError naming a value
  // that is missing or wrong, and when the restart it reads is after the checkpoint's step.
  void SaveState(Checkpoint* checkpoint) const;
  void LoadState(const Checkpoint& checkpoint);
  // Version 1 and 2 files: the corrections' block at `param_offset` of the legacy parameters, and
  // `state_size` values of the legacy model state at `state`: LegacyStateSize(), or (older files)
  // the update state alone, or none, in which case the corrections' Adam step is estimated from the
  // checkpoint's step.
  size_t LegacyStateSize() const {
    return CameraCorrections::kUpdateStateHeader + corrections_.n_params() + kRestartState;
  }
  bool IsLegacyStateSize(size_t size) const;
  void LoadLegacyState(const Checkpoint& checkpoint, size_t param_offset, const float* state, size_t state_size);

 private:
  static constexpr size_t kRestartState = 3;
  // The policies behind Settle.
  bool FieldRestartDue(int64_t field_step, double run_progress, double correction_deg);
  bool GoodPosesResetDue(int64_t field_step, double correction_deg) const;
  bool HeldForGoodPoses(int64_t field_step) const;
  // After a load: checks the restart against the checkpoint's step, and tells held good poses
  // (their corrections exactly zero after the check) from others.
  void AfterLoad(int64_t step);

  CameraRefinementOptions options_;
  const PreparedScene* scene_;
  std::vector<int> slot_of_view_;
  CameraCorrections corrections_;
  // Backward's buffers: d L / d sample positions, and each thread's sum of the cameras' gradient.
  std::vector<float> d_positions_;
  std::vector<std::vector<double>> thread_grads_;
  // The field restart: the training steps and run progress before it (0 if none), the mean
  // correction then, and the settling test's correction at its last window.
  int64_t steps_before_restart_ = 0;
  double restart_progress_ = 0, restart_correction_deg_ = 0, window_correction_deg_ = 0;
  // Whether the good-poses check zeroed the corrections (known, after a resume, only while they are
  // held: a checkpoint keeps no flag, the held corrections are exactly zero).
  bool good_poses_reset_ = false;
};

}  // namespace nerf

#endif  // NERF_MODELS_FAST_CAMERA_REFINER_H_
