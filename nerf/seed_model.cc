#include "nerf/seed_model.h"

#include <sstream>

#include "util/error.h"

namespace nerf {

void SeedNerfModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params = trainer_.params();
  checkpoint->adam_m = trainer_.adam().first_moment();
  checkpoint->adam_v = trainer_.adam().second_moment();
  checkpoint->step = trainer_.step();
  checkpoint->extra.clear();
}

void SeedNerfModel::LoadState(const Checkpoint& checkpoint) {
  CheckInput(checkpoint.params.size() == trainer_.params().size(), "checkpoint", "has ",
             checkpoint.params.size(), " parameters but the NeRF configured here has ",
             trainer_.params().size());
  trainer_.params() = checkpoint.params;
  trainer_.adam().first_moment() = checkpoint.adam_m;
  trainer_.adam().second_moment() = checkpoint.adam_v;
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
