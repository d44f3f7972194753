// .npy files: parsed, and what parses serialises back to an array that parses the same.
#include "datasets/npy.h"
#include "fuzz/fuzz_target.h"

namespace {

void FuzzNpy(const std::string& bytes) {
  const nerf::NpyArray array = nerf::ParseNpy(bytes, "fuzz.npy");
  FUZZ_CHECK(array.data.size() == array.size());
  const nerf::NpyArray again = nerf::ParseNpy(nerf::SerializeNpy(array), "again.npy");
  FUZZ_CHECK(again.shape == array.shape);
  FUZZ_CHECK(again.data.size() == array.data.size());
}

}  // namespace

NERF_FUZZ_TARGET(FuzzNpy)
