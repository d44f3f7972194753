#include "nerf/models/seed/seed_model.h"

#include <sstream>

#include "util/error.h"

namespace nerf {

void SeedNerfModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->params.clear();
  checkpoint->adam_m.clear();
  checkpoint->adam_v.clear();
  AppendOptimisedBlock(trainer_.params().data(), trainer_.params().size(), trainer_.adam(), checkpoint);
  checkpoint->step = trainer_.step();
  checkpoint->extra.clear();
}

void SeedNerfModel::LoadState(const Checkpoint& checkpoint) {
  CheckInput(checkpoint.params.size() == trainer_.params().size(), "checkpoint", "has ",
             checkpoint.params.size(), " parameters but the NeRF configured here has ",
             trainer_.params().size());
  CheckInput(checkpoint.adam_m.size() == checkpoint.params.size() &&
                 checkpoint.adam_v.size() == checkpoint.params.size(),
             "checkpoint", "optimiser state does not match the parameters");
  ReadOptimisedBlock(checkpoint, 0, checkpoint.params.size(), trainer_.params().data(), &trainer_.adam());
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
