// For tests of what consumes a TrainableModel (the export, camera files): a model that trains
// nothing, renders blank images and saves no state; a test overrides what it needs to answer.
#ifndef NERF_MODELS_STUB_MODEL_H_
#define NERF_MODELS_STUB_MODEL_H_

#include <string>

#include "nerf/models/model.h"

namespace nerf {

class StubModel : public TrainableModel {
 public:
  StepStats Step() override { return {}; }
  int64_t step() const override { return 0; }
  RenderedImage Render(const PinholeCamera& camera, const Eigen::Matrix4d&) const override {
    return RenderedImage(camera.width, camera.height);
  }
  void SaveState(Checkpoint*) const override {}
  void LoadState(const Checkpoint&) override {}
  std::string Describe() const override { return "stub"; }
};

}  // namespace nerf

#endif  // NERF_MODELS_STUB_MODEL_H_
