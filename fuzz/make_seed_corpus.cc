// Writes the seed corpus of the fuzz targets (fuzz/corpus/NAME/seed_*) from the embedded scenes
// and small files made with the project's own writers. Run from the repository root after a
// format changes: build/fuzz/make_seed_corpus fuzz/corpus
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "datasets/npy.h"
#include "nerf/core/checkpoint.h"
#include "pipeline/config.h"
#include "sfm/colmap_model.h"
#include "util/atomic_file.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

void Write(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  WriteStringAtomically((dir / name).string(), bytes);
}

void NpySeeds(const fs::path& root) {
  const std::string fern = ReadFileToString("datasets/fern/poses_bounds.npy");
  Write(root / "npy", "seed_fern_poses_bounds.npy", fern);
  NpyArray small;
  small.dtype = NpyDtype::kFloat32;
  small.shape = {2, 3, 2};
  for (int i = 0; i < 12; ++i) small.data.push_back(0.5 * i - 2);
  Write(root / "npy", "seed_float32_3d.npy", SerializeNpy(small));

  Write(root / "poses_bounds", "seed_fern.npy", fern);
  NpyArray three = ParseNpy(fern, "fern");
  three.shape[0] = 3;
  three.data.resize(3 * 17);
  Write(root / "poses_bounds", "seed_fern_three_rows.npy", SerializeNpy(three));
}

void TransformsSeeds(const fs::path& root) {
  json transforms = json::parse(ReadFileToString("datasets/lego_small/transforms_train.json"));
  transforms["frames"].erase(transforms["frames"].begin() + 2, transforms["frames"].end());
  Write(root / "transforms_json", "seed_lego_two_frames.json", transforms.dump(1));
}

json CheckpointMetadata() {
  return {
      {"config", ConfigToJson(PipelineConfig{})}, {"data", "/data/scene"}, {"llff_downsample", 8}, {"space", "ndc"}};
}

void ConfigSeeds(const fs::path& root) {
  Write(root / "config_json", "seed_defaults.json", ConfigToJson(PipelineConfig{}).dump(1));
  Write(root / "config_json", "seed_few_values.json", R"({"steps": 5, "seed": 3, "fast": {"grid": {"levels": 8}}})");
}

void CheckpointSeeds(const fs::path& root) {
  Checkpoint checkpoint;
  checkpoint.SetBytes(Checkpoint::kConfigKey, CheckpointMetadata().dump());
  checkpoint.SetInteger(Checkpoint::kStepKey, 7);
  const float params[4] = {0.25f, -1.0f, 2.0f, 0.0f};
  checkpoint.SetTensor("field.params", params, 4);
  checkpoint.SetTensor("sampler.occupancy_density", {1, 1, 2}, {1.0f, 2.0f});
  checkpoint.SetReal("cameras.restart_progress", 0.25);
  checkpoint.SetBytes("render.baked_grid", "baked");
  const std::string temp = (fs::temp_directory_path() / "nerf_seed.ckpt").string();
  SaveCheckpoint(temp, checkpoint);
  const std::string file = ReadFileToString(temp);
  fs::remove(temp);
  Write(root / "checkpoint", "seed_tiny_without_checksum.ckpt", file.substr(0, file.size() - 8));
}

void ColmapSeeds(const fs::path& root) {
  ColmapModel model;
  model.cameras[1] = {1, "SIMPLE_RADIAL", 504, 378, {400.0, 252.0, 189.0, 0.01}};
  for (uint32_t id = 1; id <= 2; ++id) {
    ColmapImage image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = "IMG_" + std::to_string(id) + ".JPG";
    image.cam_from_world_rotation = Eigen::Quaterniond::Identity();
    image.cam_from_world_translation = Eigen::Vector3d(0.1 * id, 0, 0);
    image.num_points2d = 2;
    image.point3d_ids = {10, 11};
    model.images[id] = image;
  }
  model.points[10] = {Eigen::Vector3d(0, 0, 3), 0.5, {1, 2}};
  model.points[11] = {Eigen::Vector3d(1, 0, 4), 0.7, {1, 2}};
  const fs::path dir = fs::temp_directory_path() / "nerf_seed_model";
  fs::create_directories(dir);
  WriteColmapBinaryModel(dir.string(), model);
  const std::string cameras = ReadFileToString((dir / "cameras.bin").string());
  const std::string images = ReadFileToString((dir / "images.bin").string());
  const std::string points = ReadFileToString((dir / "points3D.bin").string());
  fs::remove_all(dir);
  const uint32_t lengths[2] = {static_cast<uint32_t>(cameras.size()), static_cast<uint32_t>(images.size())};
  Write(root / "colmap_model", "seed_two_images.bin",
        std::string(reinterpret_cast<const char*>(lengths), sizeof(lengths)) + cameras + images + points);
}

}  // namespace
}  // namespace nerf

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seed_corpus CORPUS_DIR (run from the repository root)\n");
    return 2;
  }
  const std::filesystem::path root = argv[1];
  nerf::NpySeeds(root);
  nerf::TransformsSeeds(root);
  nerf::ConfigSeeds(root);
  nerf::CheckpointSeeds(root);
  nerf::ColmapSeeds(root);
  std::printf("seeds written under %s\n", root.string().c_str());
  return 0;
}
