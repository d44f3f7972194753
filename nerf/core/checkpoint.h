// Checkpoints: the effective configuration (JSON), the parameters and the optimiser state.
//
// File layout (little-endian): "NERFCKPT", u32 version, u64 config length, config bytes,
// u64 n_params, n_params float32 each of params, Adam m, Adam v; i64 step; u64 n_extra, n_extra
// float32 of model state that is not a parameter (the model's to lay out: the fast model's occupancy
// grid and camera-update state); from version 2, u64 n_render, n_render bytes of what the model
// prepared for rendering (a cache it can rebuild: the fast model's baked occupancy grid); u64 FNV-1a
// checksum of all preceding bytes. Version 1 files (no render bytes) still load. Written
// atomically; a truncated or corrupt file is rejected with a clear error.
#ifndef NERF_CORE_CHECKPOINT_H_
#define NERF_CORE_CHECKPOINT_H_

#include <cstdint>
#include <string>
#include <vector>

namespace nerf {

struct Checkpoint {
  std::string config_json;
  std::vector<float> params;
  std::vector<float> adam_m;
  std::vector<float> adam_v;
  int64_t step = 0;
  std::vector<float> extra;  // model state that is not optimised (e.g. occupancy densities)
  std::string render_cache;  // what the model baked for rendering; empty: nothing (it rebuilds it)
};

void SaveCheckpoint(const std::string& path, const Checkpoint& checkpoint);
// Throws InputError naming the file: missing, not a checkpoint, truncated, or checksum mismatch.
Checkpoint LoadCheckpoint(const std::string& path);
// The same from the file's bytes; `path` names it in errors.
Checkpoint ParseCheckpoint(const std::string& bytes, const std::string& path);
// The checksum a file ends with: FNV-1a of all the bytes before it.
uint64_t CheckpointChecksum(const std::string& body);

}  // namespace nerf

#endif  // NERF_CORE_CHECKPOINT_H_
