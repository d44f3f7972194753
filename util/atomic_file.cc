#include "util/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

std::string TempPathFor(const std::string& path) {
  static std::atomic<int> counter{0};
  const fs::path target(path);
  const std::string name = StrCat(".", target.stem().string(), ".tmp", getpid(), "-", counter++,
                                  target.extension().string());
  return (target.parent_path() / name).string();
}

}  // namespace

void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent)) {
    throw InputError(StrCat(path, ": output folder ", parent.string(), " does not exist"));
  }
  const std::string temp_path = TempPathFor(path);
  try {
    write(temp_path);
  } catch (...) {
    std::error_code ignored;
    fs::remove(temp_path, ignored);
    throw;
  }
  std::error_code error;
  fs::rename(temp_path, path, error);
  if (error) {
    fs::remove(temp_path, error);
    throw InputError(StrCat(path, ": cannot write (", error.message(), ")"));
  }
}

void WriteStringAtomically(const std::string& path, const std::string& contents) {
  WriteFileAtomically(path, [&](const std::string& temp_path) {
    std::ofstream out(temp_path, std::ios::binary);
    if (!out) throw InputError(StrCat(path, ": cannot open for writing"));
    errno = 0;
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.close();
    if (!out) {
      throw InputError(StrCat(path, ": write failed (", errno != 0 ? std::strerror(errno) : "disk full?",
                              "); the file as it was before is kept"));
    }
  });
}

std::string ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(StrCat(path, ": ", fs::exists(path) ? "cannot be read" : "file not found"));
  }
  std::ostringstream contents;
  contents << in.rdbuf();
  return contents.str();
}

}  // namespace nerf
