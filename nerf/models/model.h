// What the command line trains, evaluates and renders: one interface over the seed NeRF and the fast
// field, each owning its parameters, optimiser and sampler.
#ifndef NERF_MODELS_MODEL_H_
#define NERF_MODELS_MODEL_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"
#include "nerf/core/checkpoint.h"
#include "nerf/core/rendered_image.h"
#include "nerf/core/step_stats.h"
#include "util/error.h"

namespace nerf {

class TrainableModel {
 public:
  virtual ~TrainableModel() = default;
  // One optimisation step on the scene's training rays.
  virtual StepStats Step() = 0;
  virtual int64_t step() const = 0;
  // The fraction of the run's budget (wall clock or steps) spent so far, in [0, 1], given before
  // each Step(); models whose schedule anneals over the budget read it, others ignore it.
  virtual void SetRunProgress(double /*fraction*/) {}
  virtual RenderedImage Render(const PinholeCamera& camera,
                               const Eigen::Matrix4d& world_from_cam) const = 0;
  // Before rendering many frames: work that makes each frame cheaper, kept until the model next
  // changes (the fast model bakes a finer occupancy grid for rendering from its field, and keeps it
  // in its checkpoints); true when it did such work now. Renders without it are only slower; the end
  // of training, `nerf eval`, `nerf render` and a run's final evaluation call it, the estimates
  // while training (a few pixels each) do not.
  virtual bool PrepareForRendering() const { return false; }
  // The field's volume density (per unit length of the prepared scene's frame) at n points of that
  // frame (3n floats, x y z each; a contracted space contracts them), as rendering sees it: zero
  // where the sampler leaves space out. False for a model that cannot evaluate its field at points
  // (the seed model: `nerf export` then meshes its rendered depth maps).
  virtual bool VolumeDensityAt(const float* /*points*/, size_t /*n*/, float* /*density*/) const { return false; }
  // Parameters and optimiser state (config_json is the caller's).
  virtual void SaveState(Checkpoint* checkpoint) const = 0;
  virtual void LoadState(const Checkpoint& checkpoint) = 0;
  // One line for logs: parameter count, sampling state.
  virtual std::string Describe() const = 0;
  // Camera refinement: every view's pose (normalised frame) with the model's corrections (training
  // views; others as given) and the focal scale it learned; false for a model that keeps the
  // cameras as given.
  virtual bool RefinedCameras(std::vector<Eigen::Matrix4d>* /*world_from_cams*/, double* /*focal_scale*/) const {
    return false;
  }
  // The pose of view `view` (an index into the scene) fitted to its own photo in `steps` steps with
  // the model frozen (BARF's protocol for held-out cameras). Models without camera gradients throw.
  virtual Eigen::Matrix4d FitViewPose(int /*view*/, int /*steps*/) {
    throw InputError("this model cannot fit camera poses (use --model fast)");
  }
};

}  // namespace nerf

#endif  // NERF_MODELS_MODEL_H_
