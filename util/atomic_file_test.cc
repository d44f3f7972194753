#include "util/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

#include "util/error.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

fs::path MakeTempDir() {
  fs::path dir = fs::temp_directory_path() /
                 ("atomic_file_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                  "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(AtomicFile, WritesAndReadsBack) {
  const fs::path dir = MakeTempDir();
  const std::string path = (dir / "out.txt").string();
  WriteStringAtomically(path, "hello");
  EXPECT_EQ(ReadFileToString(path), "hello");
  WriteStringAtomically(path, "again");
  EXPECT_EQ(ReadFileToString(path), "again");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(AtomicFile, FailedWriteKeepsOldFileAndLeavesNoTemporary) {
  const fs::path dir = MakeTempDir();
  const std::string path = (dir / "out.txt").string();
  WriteStringAtomically(path, "old");
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](const std::string& temp) {
                                     WriteStringAtomically(temp, "partial");
                                     throw std::runtime_error("interrupted");
                                   }),
               std::runtime_error);
  EXPECT_EQ(ReadFileToString(path), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(AtomicFile, MissingFolderAndMissingFileAreNamed) {
  try {
    WriteStringAtomically("/nonexistent_dir_xyz/out.txt", "x");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir_xyz"), std::string::npos);
  }
  try {
    ReadFileToString("/nonexistent_file_xyz");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("file not found"), std::string::npos);
  }
}

}  // namespace
}  // namespace nerf
