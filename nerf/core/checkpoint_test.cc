#include "nerf/core/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

Checkpoint Example() {
  Checkpoint c;
  c.config_json = R"({"model": "nerf"})";
  c.params = {1.0f, -2.0f, 3.5f};
  c.adam_m = {0.1f, 0.2f, 0.3f};
  c.adam_v = {0.01f, 0.02f, 0.03f};
  c.step = 1234;
  c.extra = {7.0f, 8.0f};
  c.render_cache = std::string("\x01\x00\xff baked", 9);
  return c;
}

// The FNV-1a checksum the file ends with, for writing a version 1 file by hand.
uint64_t Fnv1a(const std::string& bytes) {
  uint64_t hash = 1469598103934665603ull;
  for (char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ull;
  }
  return hash;
}

TEST(Checkpoint, RoundTrips) {
  const std::string path = (MakeTestTempDir() / "a.ckpt").string();
  SaveCheckpoint(path, Example());
  const Checkpoint back = LoadCheckpoint(path);
  EXPECT_EQ(back.config_json, Example().config_json);
  EXPECT_EQ(back.params, Example().params);
  EXPECT_EQ(back.adam_m, Example().adam_m);
  EXPECT_EQ(back.adam_v, Example().adam_v);
  EXPECT_EQ(back.step, 1234);
  EXPECT_EQ(back.extra, Example().extra);
  EXPECT_EQ(back.render_cache, Example().render_cache);
}

// Version 1 ended with the extra state: its files load with an empty render cache.
TEST(Checkpoint, ReadsVersionOneFilesWithoutARenderCache) {
  const std::string path = (MakeTestTempDir() / "v1.ckpt").string();
  Checkpoint example = Example();
  example.render_cache.clear();
  SaveCheckpoint(path, example);
  std::string bytes = ReadFileToString(path);
  // Version 2 with an empty cache: ..., extra, u64 0, checksum. Drop the u64 and set version 1.
  bytes.resize(bytes.size() - 2 * sizeof(uint64_t));
  const uint32_t version = 1;
  bytes.replace(8, sizeof(version), reinterpret_cast<const char*>(&version), sizeof(version));
  const uint64_t checksum = Fnv1a(bytes);
  bytes.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  WriteStringAtomically(path, bytes);
  const Checkpoint back = LoadCheckpoint(path);
  EXPECT_EQ(back.params, example.params);
  EXPECT_EQ(back.step, 1234);
  EXPECT_EQ(back.extra, example.extra);
  EXPECT_TRUE(back.render_cache.empty());
}

TEST(Checkpoint, RejectsTruncatedCorruptAndForeignFiles) {
  const fs::path dir = MakeTestTempDir();
  const std::string path = (dir / "a.ckpt").string();
  SaveCheckpoint(path, Example());
  const std::string bytes = ReadFileToString(path);

  WriteStringAtomically(path, bytes.substr(0, bytes.size() - 10));
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "truncated checkpoint");
  WriteStringAtomically(path, bytes.substr(0, 20));
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "truncated checkpoint");

  std::string corrupt = bytes;
  corrupt[bytes.size() / 2] ^= 0x5a;
  WriteStringAtomically(path, corrupt);
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "checksum mismatch");

  WriteStringAtomically(path, "PK\x03\x04 a zip file, not ours");
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "not a checkpoint");
  EXPECT_INPUT_ERROR(LoadCheckpoint((dir / "missing.ckpt").string()), "file not found");
}

}  // namespace
}  // namespace nerf
