// The seed NeRF (`--model nerf`) behind the TrainableModel interface.
#ifndef NERF_MODELS_SEED_SEED_MODEL_H_
#define NERF_MODELS_SEED_SEED_MODEL_H_

#include "nerf/models/model.h"
#include "nerf/models/seed/render_image.h"
#include "nerf/models/seed/trainer.h"

namespace nerf {

class SeedNerfModel : public TrainableModel {
 public:
  SeedNerfModel(const NerfModelConfig& model, const TrainOptions& options, const PreparedScene* scene)
      : trainer_(model, options, scene), scene_(scene) {}

  StepStats Step() override { return trainer_.Step(); }
  int64_t step() const override { return trainer_.step(); }
  RenderedImage Render(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam) const override {
    return RenderImage(trainer_.renderer(), trainer_.params().data(), camera, world_from_cam, scene_->space);
  }
  void SaveState(Checkpoint* checkpoint) const override;
  void LoadState(const Checkpoint& checkpoint) override;
  std::string Describe() const override;

 private:
  NerfTrainer trainer_;
  const PreparedScene* scene_;
};

}  // namespace nerf

#endif  // NERF_MODELS_SEED_SEED_MODEL_H_
