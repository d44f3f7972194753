// FastModel's state in checkpoints, and its one-line description.
#include <algorithm>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "nerf/models/fast/fast_model.h"
#include "util/error.h"

namespace nerf {

// Checkpoint parameters: the field's, then (with camera refinement) the corrections'; the same for
// Adam's moments. The extra state: the occupancy densities, then (with camera refinement) the
// camera refiner's state (FastCameraRefiner::SaveState). The render cache: the baked rendering
// grid, where one is baked for the field saved (BakedRenderGrid::Pack).
void FastModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params.clear();
  checkpoint->adam_m.clear();
  checkpoint->adam_v.clear();
  AppendOptimisedBlock(params_.data(), params_.size(), adam_, checkpoint);
  checkpoint->step = step();
  checkpoint->extra = sampler_.occupancy().density();
  if (cameras_) cameras_->SaveState(checkpoint);
  checkpoint->render_cache = render_grid_.Pack();
}

void FastModel::LoadState(const Checkpoint& checkpoint) {
  const size_t n_cameras = cameras_ ? cameras_->corrections().n_params() : 0, n = params_.size() + n_cameras;
  CheckInput(checkpoint.params.size() == n, "checkpoint", "has ", checkpoint.params.size(),
             " parameters but the fast model configured here has ", n,
             cameras_ ? StrCat(" (", params_.size(), " of the field, ", n_cameras, " of the cameras)") : std::string());
  const size_t occupancy = sampler_.occupancy().density().size();
  // Checkpoints written before the cameras' update state was saved hold the occupancy grid alone;
  // those written before field restarts, no restart state (FastCameraRefiner::LoadState).
  const size_t extra = checkpoint.extra.size();
  CheckInput(extra == occupancy || (cameras_ && extra > occupancy && cameras_->IsStateSize(extra - occupancy)),
             "checkpoint", "occupancy grid size does not match the configuration");
  CheckInput(checkpoint.adam_m.size() == n && checkpoint.adam_v.size() == n, "checkpoint",
             "optimiser state does not match the parameters");
  const size_t field_end = ReadOptimisedBlock(checkpoint, 0, params_.size(), params_.data(), &adam_);
  if (cameras_) cameras_->LoadState(checkpoint, field_end, checkpoint.extra.data() + occupancy, extra - occupancy);
  adam_.set_step(checkpoint.step - steps_before_restart());
  sampler_.occupancy().density().assign(checkpoint.extra.begin(), checkpoint.extra.begin() + occupancy);
  sampler_.occupancy().RefreshOccupancy();
  render_grid_.Unpack(checkpoint.render_cache, sampler_.occupancy(), sampler_.box().min, sampler_.box().max);
}

std::string FastModel::Describe() const {
  std::ostringstream out;
  out << "fast field: " << field_.layout.n_params() << " parameters (" << field_.layout.grid().n_params()
      << " in hash tables), " << loop_.batch_rays << " rays/step, " << loop_.mean_samples_per_ray << " samples/ray ("
      << 100.0 * loop_.occluded_fraction << "% behind opaque), occupancy "
      << 100.0 * sampler_.occupancy().OccupiedFraction() << "%";
  if (rays_.random_backgrounds()) {
    out << ", trained on random backgrounds";
  }
  if (loop_.distortion_weight > 0) {
    out << ", distortion loss x" << loop_.distortion_weight << " (last step's mean " << loop_.mean_distortion << ")";
  }
  if (cameras_) out << ", " << cameras_->Describe();
  if (config_.render_occupancy_factor > 1) {
    const double points = RenderOccupancyPoints();
    if (points > 0) {
      out << "; evaluations and videos march a " << config_.render_occupancy_factor
          << "x finer occupancy grid baked from the field (" << std::round(points / 1e5) / 10 << " M points)";
    } else {
      out << "; evaluations and videos march the training occupancy grid (a " << config_.render_occupancy_factor
          << "x finer one would take over " << config_.render_occupancy_max_points / 1e6 << " M points to bake)";
    }
  }
  return out.str();
}

}  // namespace nerf
