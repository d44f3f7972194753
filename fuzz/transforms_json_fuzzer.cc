// transforms_*.json of Blender scenes: parsed and checked as the Blender loader does.
#include "datasets/blender_loader.h"
#include "fuzz/fuzz_target.h"

namespace {

void FuzzTransforms(const std::string& bytes) {
  const nerf::BlenderTransforms transforms = nerf::ParseBlenderTransforms(bytes, "fuzz/transforms_train.json");
  FUZZ_CHECK(transforms.camera_angle_x > 0 && !transforms.frames.empty());
  for (const nerf::BlenderFrame& frame : transforms.frames) FUZZ_CHECK(frame.world_from_cam.allFinite());
}

}  // namespace

NERF_FUZZ_TARGET(FuzzTransforms)
