// FastModel's state in checkpoints, and its one-line description.
#include <algorithm>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "nerf/models/fast/fast_model.h"
#include "util/error.h"

namespace nerf {

namespace {

// The render cache: the baked rendering grid as i32 render_occupancy_factor, i32
// render_occupancy_points, then its OccupancyGrid::PackedOccupancy bytes.
constexpr size_t kRenderCacheHeader = 2 * sizeof(int32_t);

}  // namespace

// Checkpoint parameters: the field's, then (with camera refinement) the corrections'; the same for
// Adam's moments. The extra state: the occupancy densities, then (with camera refinement) the
// cameras' update state (CameraCorrections::AppendUpdateState) and the field restart's
// kRestartState values (steps and progress before it, the cameras' correction then). The render
// cache: the baked rendering grid, where one is baked for the field saved.
void FastModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params.clear();
  checkpoint->adam_m.clear();
  checkpoint->adam_v.clear();
  AppendOptimisedBlock(params_.data(), params_.size(), adam_, checkpoint);
  if (cameras_) AppendOptimisedBlock(cameras_->params().data(), cameras_->n_params(), cameras_->adam(), checkpoint);
  checkpoint->step = step();
  checkpoint->extra = occupancy_.density();
  if (cameras_) {
    cameras_->AppendUpdateState(&checkpoint->extra);
    // Floats hold the step count exactly up to 2^24.
    checkpoint->extra.push_back(static_cast<float>(steps_before_restart_));
    checkpoint->extra.push_back(static_cast<float>(restart_progress_));
    checkpoint->extra.push_back(static_cast<float>(restart_correction_deg_));
  }
  checkpoint->render_cache.clear();
  std::lock_guard<std::mutex> lock(render_occupancy_mutex_);
  if (render_occupancy_) {
    const int32_t header[2] = {config_.render_occupancy_factor, config_.render_occupancy_points};
    const std::vector<uint8_t> packed = render_occupancy_->PackedOccupancy();
    checkpoint->render_cache.assign(reinterpret_cast<const char*>(header), kRenderCacheHeader);
    checkpoint->render_cache.append(packed.begin(), packed.end());
  }
}

void FastModel::LoadRenderCache(const std::string& cache) {
  DropRenderOccupancy();
  if (cache.empty()) return;
  CheckInput(cache.size() >= kRenderCacheHeader, "checkpoint", "render cache of ", cache.size(), " bytes is truncated");
  int32_t header[2];
  std::memcpy(header, cache.data(), kRenderCacheHeader);
  // Baked with another refinement than this configuration's: left out, baked again when asked.
  if (header[0] != config_.render_occupancy_factor || header[1] != config_.render_occupancy_points) return;
  OccupancyGridConfig fine = occupancy_.config();
  fine.resolution *= config_.render_occupancy_factor;
  const std::vector<uint8_t> packed(cache.begin() + kRenderCacheHeader, cache.end());
  try {
    auto grid = std::make_unique<OccupancyGrid>(OccupancyGrid::FromPackedOccupancy(fine, box_.min, box_.max, packed));
    std::lock_guard<std::mutex> lock(render_occupancy_mutex_);
    render_occupancy_ = std::move(grid);
  } catch (const std::invalid_argument& e) {
    throw InputError(StrCat("checkpoint: baked rendering grid does not fit the occupancy grid (", e.what(), ")"));
  }
}

void FastModel::LoadState(const Checkpoint& checkpoint) {
  const size_t n_cameras = cameras_ ? cameras_->n_params() : 0, n = params_.size() + n_cameras;
  CheckInput(checkpoint.params.size() == n, "checkpoint", "has ", checkpoint.params.size(),
             " parameters but the fast model configured here has ", n,
             cameras_ ? StrCat(" (", params_.size(), " of the field, ", n_cameras, " of the cameras)") : std::string());
  const size_t occupancy = occupancy_.density().size();
  const size_t camera_state = cameras_ ? CameraCorrections::kUpdateStateHeader + n_cameras : 0;
  // Checkpoints written before the cameras' update state was saved hold the occupancy grid alone;
  // those written before field restarts, no restart state.
  const size_t extra = checkpoint.extra.size();
  const bool has_restart_state = cameras_ && extra == occupancy + camera_state + kRestartState;
  const bool has_camera_state = cameras_ && (extra == occupancy + camera_state || has_restart_state);
  CheckInput(extra == occupancy || has_camera_state, "checkpoint",
             "occupancy grid size does not match the configuration");
  steps_before_restart_ = 0;
  restart_progress_ = restart_correction_deg_ = window_correction_deg_ = 0;
  if (has_restart_state) {
    const float* restart = checkpoint.extra.data() + occupancy + camera_state;
    steps_before_restart_ = static_cast<int64_t>(restart[0]);
    restart_progress_ = restart[1];
    restart_correction_deg_ = restart[2];
  }
  CheckInput(steps_before_restart_ >= 0 && steps_before_restart_ <= checkpoint.step, "checkpoint",
             "field restart after its step");
  CheckInput(checkpoint.adam_m.size() == n && checkpoint.adam_v.size() == n, "checkpoint",
             "optimiser state does not match the parameters");
  const size_t field_end = ReadOptimisedBlock(checkpoint, 0, params_.size(), params_.data(), &adam_);
  adam_.set_step(checkpoint.step - steps_before_restart_);
  if (cameras_) {
    ReadOptimisedBlock(checkpoint, field_end, n_cameras, cameras_->params().data(), &cameras_->adam());
    if (has_camera_state) {
      cameras_->LoadUpdateState(checkpoint.extra.data() + occupancy);
    } else {  // an estimate: one camera step per training step since start_step
      cameras_->adam().set_step(std::max<int64_t>(0, checkpoint.step - config_.cameras.start_step));
    }
  }
  good_poses_reset_ = false;
  if (cameras_ && steps_before_restart_ == 0 && config_.cameras.good_poses_check_step > config_.cameras.start_step &&
      checkpoint.step >= config_.cameras.good_poses_check_step) {
    const std::vector<float>& p = cameras_->params();
    good_poses_reset_ = std::all_of(p.begin(), p.end(), [](float x) { return x == 0.0f; });
  }
  occupancy_.density().assign(checkpoint.extra.begin(), checkpoint.extra.begin() + occupancy);
  occupancy_.RefreshOccupancy();
  LoadRenderCache(checkpoint.render_cache);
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
  if (steps_before_restart_ > 0) {
    out << ", field started over at step " << steps_before_restart_ << " (" << std::round(100 * restart_progress_)
        << "% of the run) once the cameras had moved " << restart_correction_deg_ << " deg";
  }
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
