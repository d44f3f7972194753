// FastModel's state in checkpoints, and its one-line description.
#include <algorithm>
#include <sstream>

#include "nerf/fast_model.h"
#include "util/error.h"

namespace nerf {

// Checkpoint parameters: the field's, then (with camera refinement) the corrections'; the same for
// Adam's moments. The cameras' Adam step count follows from the field's and start_step.
void FastModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params.assign(params_.begin(), params_.end());
  checkpoint->adam_m.assign(adam_.first_moment().begin(), adam_.first_moment().end());
  checkpoint->adam_v.assign(adam_.second_moment().begin(), adam_.second_moment().end());
  if (cameras_) {
    const Adam& adam = cameras_->adam();
    checkpoint->params.insert(checkpoint->params.end(), cameras_->params().begin(), cameras_->params().end());
    checkpoint->adam_m.insert(checkpoint->adam_m.end(), adam.first_moment().begin(), adam.first_moment().end());
    checkpoint->adam_v.insert(checkpoint->adam_v.end(), adam.second_moment().begin(), adam.second_moment().end());
  }
  checkpoint->step = adam_.step();
  checkpoint->extra = occupancy_.density();
}

void FastModel::LoadState(const Checkpoint& checkpoint) {
  const size_t n_cameras = cameras_ ? cameras_->n_params() : 0, n = params_.size() + n_cameras;
  CheckInput(checkpoint.params.size() == n, "checkpoint", "has ", checkpoint.params.size(),
             " parameters but the fast model configured here has ", n,
             cameras_ ? StrCat(" (", params_.size(), " of the field, ", n_cameras, " of the cameras)") : std::string());
  CheckInput(checkpoint.extra.size() == occupancy_.density().size(), "checkpoint",
             "occupancy grid size does not match the configuration");
  CheckInput(checkpoint.adam_m.size() == n && checkpoint.adam_v.size() == n, "checkpoint",
             "optimiser state does not match the parameters");
  const size_t field = params_.size();
  params_.assign(checkpoint.params.begin(), checkpoint.params.begin() + field);
  adam_.first_moment().assign(checkpoint.adam_m.begin(), checkpoint.adam_m.begin() + field);
  adam_.second_moment().assign(checkpoint.adam_v.begin(), checkpoint.adam_v.begin() + field);
  adam_.set_step(checkpoint.step);
  if (cameras_) {
    Adam& adam = cameras_->adam();
    cameras_->params().assign(checkpoint.params.begin() + field, checkpoint.params.end());
    adam.first_moment().assign(checkpoint.adam_m.begin() + field, checkpoint.adam_m.end());
    adam.second_moment().assign(checkpoint.adam_v.begin() + field, checkpoint.adam_v.end());
    adam.set_step(std::max<int64_t>(0, checkpoint.step - config_.cameras.start_step));
  }
  occupancy_.density() = checkpoint.extra;
  occupancy_.RefreshOccupancy();
}

std::string FastModel::Describe() const {
  std::ostringstream out;
  out << "fast field: " << layout_.n_params() << " parameters (" << layout_.grid().n_params()
      << " in hash tables), " << batch_rays_ << " rays/step, " << mean_samples_per_ray_
      << " samples/ray (" << 100.0 * last_occluded_fraction_ << "% behind opaque), occupancy "
      << 100.0 * occupancy_.OccupiedFraction() << "%";
  if (TrainsOnRandomBackgrounds()) {
    out << ", trained on random backgrounds";
  }
  if (distortion_weight_ > 0) {
    out << ", distortion loss x" << distortion_weight_ << " (last step's mean " << mean_distortion_ << ")";
  }
  if (cameras_) out << ", " << DescribeCorrections(*cameras_);
  return out.str();
}

}  // namespace nerf
