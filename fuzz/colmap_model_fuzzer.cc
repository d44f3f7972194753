// COLMAP's binary model (cameras.bin, images.bin, points3D.bin), read as the pose pipeline reads
// sparse/N. The input holds the three files: two little-endian u32 lengths (cameras.bin's,
// images.bin's), those files' bytes, then points3D.bin to the end.
#include <algorithm>
#include <cstring>

#include "fuzz/fuzz_target.h"
#include "sfm/colmap_model.h"

namespace {

void FuzzColmapModel(const std::string& bytes) {
  if (bytes.size() < 8) return;
  uint32_t lengths[2];
  std::memcpy(lengths, bytes.data(), sizeof(lengths));
  const size_t cameras_size = std::min<size_t>(lengths[0], bytes.size() - 8);
  const size_t images_size = std::min<size_t>(lengths[1], bytes.size() - 8 - cameras_size);
  const std::string cameras = bytes.substr(8, cameras_size);
  const std::string images = bytes.substr(8 + cameras_size, images_size);
  const std::string points = bytes.substr(8 + cameras_size + images_size);
  const nerf::ColmapModel model = nerf::ParseColmapBinaryModel(cameras, images, points, "fuzz/sparse/0");
  for (const auto& [id, image] : model.images) FUZZ_CHECK(model.cameras.count(image.camera_id) == 1);
  model.MeanReprojectionError();
}

}  // namespace

NERF_FUZZ_TARGET(FuzzColmapModel)
