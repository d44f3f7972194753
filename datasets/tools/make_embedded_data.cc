// Builds the small scenes embedded in datasets/ from the full ones in ../shared/data:
//   datasets/fern/   the 20 fern photos at 1/4 size (1008x756 JPEG, EXIF kept) + reference poses
//   datasets/lego_small/  the lego train (100) and test (25) views at 100x100 RGBA PNG
// Usage: make_embedded_data SHARED_DATA_DIR DATASETS_DIR
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "datasets/image.h"
#include "datasets/llff_loader.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr int kFernWidth = 1008, kFernHeight = 756;
constexpr int kLegoSize = 100;

void MakeFern(const fs::path& shared, const fs::path& out) {
  fs::create_directories(out / "images");
  for (const std::string& file : nerf::ListImageFiles((shared / "fern" / "images").string())) {
    const fs::path target = out / "images" / fs::path(file).filename();
    nerf::ResizeImageFile(file, target.string(), kFernWidth, kFernHeight);
    std::cout << "wrote " << target.string() << "\n";
  }
  fs::copy_file(shared / "fern" / "poses_bounds.npy", out / "poses_bounds.npy",
                fs::copy_options::overwrite_existing);
}

void MakeLego(const fs::path& shared, const fs::path& out) {
  for (const char* split : {"train", "test"}) {
    const std::string name = std::string("transforms_") + split + ".json";
    json root = json::parse(nerf::ReadFileToString((shared / "lego" / name).string()));
    fs::create_directories(out / split);
    for (const json& frame : root["frames"]) {
      const std::string file = frame["file_path"].get<std::string>() + ".png";
      nerf::ResizeImageFile((shared / "lego" / file).string(), (out / file).lexically_normal().string(),
                            kLegoSize, kLegoSize);
    }
    nerf::WriteStringAtomically((out / name).string(), root.dump(2) + "\n");
    std::cout << "wrote " << (out / name).string() << " (" << root["frames"].size() << " frames)\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: make_embedded_data SHARED_DATA_DIR DATASETS_DIR\n";
    return 2;
  }
  try {
    MakeFern(argv[1], fs::path(argv[2]) / "fern");
    MakeLego(argv[1], fs::path(argv[2]) / "lego_small");
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
