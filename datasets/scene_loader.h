// Loads a scene folder whatever its format: LLFF (poses_bounds.npy) or Blender (transforms_*.json).
#ifndef DATASETS_SCENE_LOADER_H_
#define DATASETS_SCENE_LOADER_H_

#include <string>

#include "datasets/blender_loader.h"
#include "datasets/llff_loader.h"
#include "datasets/scene.h"

namespace nerf {

enum class SceneFormat { kLlff, kBlender };

// Detects the format from the files present; throws InputError naming the folder if neither is there.
SceneFormat DetectSceneFormat(const std::string& scene_dir);

struct SceneLoadOptions {
  LlffOptions llff;
  BlenderOptions blender;
};

Scene LoadScene(const std::string& scene_dir, const SceneLoadOptions& options = SceneLoadOptions());

}  // namespace nerf

#endif  // DATASETS_SCENE_LOADER_H_
