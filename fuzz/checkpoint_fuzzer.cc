// Checkpoint files: the container (today's named values, and versions 1 and 2), then the
// configuration and metadata it holds, as `nerf eval`, `render` and `export` read them. The input is a checkpoint
// without its trailing checksum, which the target appends, so that mutations reach past the checksum test into the
// metadata.
#include "fuzz/fuzz_target.h"
#include "nerf/core/checkpoint.h"
#include "pipeline/session.h"

namespace {

void FuzzCheckpoint(const std::string& body) {
  std::string file = body;
  const uint64_t checksum = nerf::CheckpointChecksum(body);
  file.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  const nerf::Checkpoint checkpoint = nerf::ParseCheckpoint(file, "fuzz.ckpt");
  for (const auto& [key, value] : checkpoint.values()) {
    if (value.type != nerf::CheckpointValue::Type::kTensor) continue;
    uint64_t count = 1;
    for (uint64_t dim : value.shape) count *= dim;
    FUZZ_CHECK(count == value.floats.size());
  }
  // A file of today's version is written back byte for byte; an older one comes back the same.
  const std::string written = nerf::SerializeCheckpoint(checkpoint);
  if (checkpoint.version() == nerf::Checkpoint::kVersion) FUZZ_CHECK(written == file);
  FUZZ_CHECK(nerf::SerializeCheckpoint(nerf::ParseCheckpoint(written, "fuzz.ckpt")) == written);
  nerf::ParseCheckpointMetadata(checkpoint, "fuzz.ckpt");
}

}  // namespace

NERF_FUZZ_TARGET(FuzzCheckpoint)
