#include "nerf/seed_model.h"

#include <sstream>

#include "util/error.h"

namespace nerf {

void SeedNerfModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params = trainer_.params();
  checkpoint->adam_m.assign(trainer_.adam().first_moment().begin(), trainer_.adam().first_moment().end());
  checkpoint->adam_v.assign(trainer_.adam().second_moment().begin(), trainer_.adam().second_moment().end());
  checkpoint->step = trainer_.step();
  checkpoint->extra.clear();
}

void SeedNerfModel::LoadState(const Checkpoint& checkpoint) {
  CheckInput(checkpoint.params.size() == trainer_.params().size(), "checkpoint", "has ",
             checkpoint.params.size(), " parameters but the NeRF configured here has ",
             trainer_.params().size());
  trainer_.params() = checkpoint.params;
  CheckInput(checkpoint.adam_m.size() == checkpoint.params.size() &&
                 checkpoint.adam_v.size() == checkpoint.params.size(),
             "checkpoint", "optimiser state does not match the parameters");
  trainer_.adam().first_moment().assign(checkpoint.adam_m.begin(), checkpoint.adam_m.end());
  trainer_.adam().second_moment().assign(checkpoint.adam_v.begin(), checkpoint.adam_v.end());
  trainer_.adam().set_step(checkpoint.step);
}

std::string SeedNerfModel::Describe() const {
  std::ostringstream out;
  const NerfModelConfig& config = trainer_.renderer().config();
  out << "seed NeRF: " << trainer_.renderer().n_params() << " parameters, " << config.n_samples
      << " coarse + " << config.n_importance << " fine samples per ray";
  return out.str();
}

}  // namespace nerf
