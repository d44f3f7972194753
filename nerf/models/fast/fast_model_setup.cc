// The fast model's rules that follow from its options and the scene, apart from the model itself:
// the options' check, the sampling box of each scene space, the choice of random backgrounds, and
// the learning-rate schedule (each tested on its own and printed by the setup report).
#include <Eigen/Dense>
#include <cmath>

#include "nerf/cameras/scene_setup.h"
#include "nerf/models/fast/fast_model_config.h"
#include "nerf/optim/adam.h"
#include "util/error.h"

namespace nerf {

void FastModelConfig::Check() const {
  CheckOptionValues(*this);
  field.Check();
  if (max_batch_rays < initial_batch_rays) throw InputError("need initial_batch_rays <= max_batch_rays");
  if (occupancy.resolution * render_occupancy_factor > 512) {
    throw InputError(StrCat("occupancy.resolution x render_occupancy_factor is ",
                            occupancy.resolution * render_occupancy_factor,
                            "; the rendering grid may have at most 512 cells per side"));
  }
}

SamplingBox MakeSamplingBox(const PreparedScene& scene, const FastModelConfig& config) {
  SamplingBox box;
  if (scene.space.ndc) {
    box.min = Eigen::Vector3f(-1.5f, -1.5f, -1.0f);
    box.max = Eigen::Vector3f(1.5f, 1.5f, 1.0f);
    box.step = 2.0f / config.ndc_depth_steps;
  } else if (scene.space.contracted) {
    box.contracted = true;
    box.min = Eigen::Vector3f::Constant(-2.0f);
    box.max = Eigen::Vector3f::Constant(2.0f);
    box.step = (box.max - box.min).norm() / config.marching_steps;
    box.outer_range = static_cast<float>(1.0 / config.outer_lattice_scale);
  } else {
    const Eigen::Vector3d focus = FocusPoint(scene);
    double distance = 0;
    for (const PreparedView& view : scene.views) {
      distance += (view.world_from_cam.block<3, 1>(0, 3) - focus).norm();
    }
    distance /= scene.views.size();
    const PinholeCamera& camera = scene.views.front().camera;
    const double half = distance * 0.5 * camera.width / camera.fx;
    box.min = (focus.array() - half).cast<float>();
    box.max = (focus.array() + half).cast<float>();
    box.step = (box.max - box.min).norm() / config.marching_steps;
  }
  return box;
}

bool TrainsOnRandomBackgrounds(const FastModelConfig& config, const PreparedScene& scene) {
  if (scene.has_alpha) return scene.white_background && config.random_background;
  return config.random_background_opaque && !scene.space.contracted;
}

double FastLearningRate(const FastModelConfig& config, int64_t step, double progress) {
  const double decay_ksteps = config.lrate_decay;
  const double stepped =
      decay_ksteps > 0 ? DecayedLearningRate(config.learning_rate, decay_ksteps, step) : config.learning_rate;
  const double anneal_exponent = config.budget_decay_shape == "steps"
                                     ? ((progress >= 0.5) + (progress >= 0.75) + (progress >= 0.9)) / 3.0
                                     : progress;
  return stepped * std::pow(config.budget_decay, anneal_exponent);
}

SetupChoice FastLearningRateChoice(const FastModelConfig& config) {
  const double decay_ksteps = config.lrate_decay;
  const double anneal = config.budget_decay;
  const std::string step_decay = decay_ksteps > 0 ? StrCat("10x down per ", decay_ksteps, "k steps (fast.lrate_decay)")
                                                  : "no step decay (fast.lrate_decay 0)";
  const std::string shape = config.budget_decay_shape == "steps" ? " in drops at 1/2, 3/4, 9/10 of it" : "";
  const std::string budget =
      anneal < 1 ? StrCat("x", anneal, " over the budget", shape, " (fast.budget_decay)")
                 : "no anneal over the budget (fast.budget_decay 1)";
  const std::string value = decay_ksteps > 0 && anneal < 1 ? "step decay + anneal"
                            : decay_ksteps > 0             ? "step decay"
                            : anneal < 1                   ? "anneal only"
                                                           : "constant";
  return {"learning_rate", value, StrCat(config.learning_rate, ", ", step_decay, ", ", budget)};
}

}  // namespace nerf
