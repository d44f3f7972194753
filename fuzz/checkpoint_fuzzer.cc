// Checkpoint files: the container, then the configuration and metadata it holds, as `nerf eval`,
// `render` and `export` read them. The input is a checkpoint without its trailing checksum, which
// the target appends, so that mutations reach past the checksum test into the metadata.
#include "fuzz/fuzz_target.h"
#include "nerf/core/checkpoint.h"
#include "pipeline/session.h"

namespace {

void FuzzCheckpoint(const std::string& body) {
  std::string file = body;
  const uint64_t checksum = nerf::CheckpointChecksum(body);
  file.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  const nerf::Checkpoint checkpoint = nerf::ParseCheckpoint(file, "fuzz.ckpt");
  FUZZ_CHECK(checkpoint.adam_m.size() == checkpoint.params.size());
  FUZZ_CHECK(checkpoint.adam_v.size() == checkpoint.params.size());
  nerf::ParseCheckpointMetadata(checkpoint, "fuzz.ckpt");
}

}  // namespace

NERF_FUZZ_TARGET(FuzzCheckpoint)
