#include "datasets/scene_loader.h"

#include <filesystem>

#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

SceneFormat DetectSceneFormat(const std::string& scene_dir) {
  CheckInput(fs::is_directory(scene_dir), scene_dir, "scene folder not found");
  if (fs::exists(fs::path(scene_dir) / "poses_bounds.npy")) return SceneFormat::kLlff;
  if (fs::exists(fs::path(scene_dir) / "transforms_train.json")) return SceneFormat::kBlender;
  throw InputError(StrCat(scene_dir,
                          ": not a scene folder (expected poses_bounds.npy for LLFF or "
                          "transforms_train.json for Blender)"));
}

Scene LoadScene(const std::string& scene_dir, const SceneLoadOptions& options) {
  switch (DetectSceneFormat(scene_dir)) {
    case SceneFormat::kLlff: return LoadLlffScene(scene_dir, options.llff);
    case SceneFormat::kBlender: return LoadBlenderScene(scene_dir, options.blender);
  }
  throw InputError(StrCat(scene_dir, ": unknown scene format"));
}

}  // namespace nerf
