// FastModel's state in checkpoints, and its one-line description.
#include <algorithm>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "nerf/models/fast/fast_model.h"
#include "util/error.h"

namespace nerf {

// Checkpoint values, each part under its own prefix: the field's parameters with their Adam state
// ("field.", SaveOptimisedBlock), the sampler's occupancy grid ("sampler."), the camera refiner's
// state ("cameras.", with camera refinement), the baked rendering grid ("render.baked_grid", where
// one is baked for the field saved), and the step.
void FastModel::SaveState(Checkpoint* checkpoint) const {
  for (const char* prefix : {"field.", "sampler.", "cameras.", "render."}) checkpoint->RemovePrefix(prefix);
  SaveOptimisedBlock("field", params_.data(), params_.size(), adam_, checkpoint);
  checkpoint->SetInteger(Checkpoint::kStepKey, step());
  sampler_.SaveState(checkpoint);
  if (cameras_) cameras_->SaveState(checkpoint);
  if (std::string baked = render_grid_.Pack(); !baked.empty()) checkpoint->SetBytes(kBakedGridKey, std::move(baked));
}

void FastModel::LoadState(const Checkpoint& checkpoint) {
  if (checkpoint.Has(Checkpoint::LegacyKeys::kParams)) return LoadLegacyState(checkpoint);
  CheckInput(cameras_ || !checkpoint.Has("cameras.params"), "checkpoint",
             "holds camera corrections, but camera refinement is off in the configuration given here");
  LoadOptimisedBlock(checkpoint, "field", params_.size(), params_.data(), &adam_);
  if (cameras_) cameras_->LoadState(checkpoint);
  CheckInput(checkpoint.step() == step(), "checkpoint", "step ", checkpoint.step(), " is not the field's ",
             adam_.step(), " after its restart at ", steps_before_restart());
  sampler_.LoadState(checkpoint);
  render_grid_.Unpack(checkpoint.Has(kBakedGridKey) ? checkpoint.Bytes(kBakedGridKey) : std::string(),
                      sampler_.occupancy(), sampler_.box().min, sampler_.box().max);
}

// Version 1 and 2 files: the legacy parameters are the field's, then (with camera refinement) the
// corrections'; the same for Adam's moments. The legacy model state: the occupancy densities, then
// (with camera refinement) the camera refiner's (FastCameraRefiner::LoadLegacyState). The legacy
// render cache: the baked rendering grid or nothing.
void FastModel::LoadLegacyState(const Checkpoint& checkpoint) {
  const size_t n_cameras = cameras_ ? cameras_->corrections().n_params() : 0, n = params_.size() + n_cameras;
  const size_t n_saved = checkpoint.Tensor(Checkpoint::LegacyKeys::kParams).size();
  CheckInput(n_saved == n, "checkpoint", "has ", n_saved, " parameters but the fast model configured here has ", n,
             cameras_ ? StrCat(" (", params_.size(), " of the field, ", n_cameras, " of the cameras)") : std::string());
  const std::vector<float>& extra = checkpoint.Tensor(Checkpoint::LegacyKeys::kExtra);
  const size_t occupancy = sampler_.occupancy().density().size();
  // Checkpoints written before the cameras' update state was saved hold the occupancy grid alone;
  // those written before field restarts, no restart state.
  CheckInput(extra.size() == occupancy ||
                 (cameras_ && extra.size() > occupancy && cameras_->IsLegacyStateSize(extra.size() - occupancy)),
             "checkpoint", "occupancy grid size does not match the configuration");
  const size_t field_end = ReadLegacyOptimisedBlock(checkpoint, 0, params_.size(), params_.data(), &adam_);
  if (cameras_) cameras_->LoadLegacyState(checkpoint, field_end, extra.data() + occupancy, extra.size() - occupancy);
  adam_.set_step(checkpoint.step() - steps_before_restart());
  sampler_.occupancy().density().assign(extra.begin(), extra.begin() + occupancy);
  sampler_.occupancy().RefreshOccupancy();
  render_grid_.Unpack(checkpoint.Bytes(Checkpoint::LegacyKeys::kRenderCache), sampler_.occupancy(), sampler_.box().min,
                      sampler_.box().max);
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
