#include "nerf/models/seed/seed_model.h"

#include <sstream>

#include "util/error.h"

namespace nerf {

// The MLPs' parameters with their Adam state under "field." (SaveOptimisedBlock), and the step.
void SeedNerfModel::SaveState(Checkpoint* checkpoint) const {
  checkpoint->RemovePrefix("field.");
  SaveOptimisedBlock("field", trainer_.params().data(), trainer_.params().size(), trainer_.adam(), checkpoint);
  checkpoint->SetInteger(Checkpoint::kStepKey, trainer_.step());
}

void SeedNerfModel::LoadState(const Checkpoint& checkpoint) {
  const size_t n = trainer_.params().size();
  if (checkpoint.Has(Checkpoint::LegacyKeys::kParams)) {  // a version 1 or 2 file: the MLPs' block alone
    CheckInput(checkpoint.Tensor(Checkpoint::LegacyKeys::kParams).size() == n, "checkpoint", "has ",
               checkpoint.Tensor(Checkpoint::LegacyKeys::kParams).size(),
               " parameters but the NeRF configured here has ", n);
    ReadLegacyOptimisedBlock(checkpoint, 0, n, trainer_.params().data(), &trainer_.adam());
    trainer_.adam().set_step(checkpoint.step());
    return;
  }
  LoadOptimisedBlock(checkpoint, "field", n, trainer_.params().data(), &trainer_.adam());
}

std::string SeedNerfModel::Describe() const {
  std::ostringstream out;
  const NerfModelConfig& config = trainer_.renderer().config();
  out << "seed NeRF: " << trainer_.renderer().n_params() << " parameters, " << config.n_samples << " coarse + "
      << config.n_importance << " fine samples per ray";
  return out.str();
}

}  // namespace nerf
