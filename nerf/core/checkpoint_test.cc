#include "nerf/core/checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

Checkpoint Example() {
  Checkpoint c;
  c.SetBytes(Checkpoint::kConfigKey, R"({"model": "nerf"})");
  c.SetInteger(Checkpoint::kStepKey, 1234);
  const float params[3] = {1.0f, -2.0f, 3.5f};
  c.SetTensor("field.params", params, 3);
  c.SetTensor("sampler.occupancy_density", {2, 1, 2}, {7.0f, 8.0f, 0.0f, -std::numeric_limits<float>::infinity()});
  c.SetTensor("empty", {0}, {});  // an empty vector's data() may be null: read and written all the same
  c.SetReal("cameras.restart_progress", 0.1 + 0.2);
  c.SetBytes("render.baked_grid", std::string("\x01\x00\xff baked", 9));
  return c;
}

// The FNV-1a checksum the file ends with, for writing older versions by hand.
uint64_t Fnv1a(const std::string& bytes) {
  uint64_t hash = 1469598103934665603ull;
  for (char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ull;
  }
  return hash;
}

template <typename V>
void Append(std::string* out, const V& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(V));
}

// A file of version 1 or 2 (nerf/core/checkpoint.h), as those versions wrote it.
std::string LegacyFile(uint32_t version, const std::vector<float>& params, const std::vector<float>& extra,
                       const std::string& render_cache) {
  std::string out = "NERFCKPT";
  Append(&out, version);
  const std::string config = R"({"model": "fast"})";
  Append(&out, static_cast<uint64_t>(config.size()));
  out += config;
  Append(&out, static_cast<uint64_t>(params.size()));
  for (int block = 0; block < 3; ++block) {  // the parameters, then Adam's two moments
    for (float p : params) Append(&out, p * (block + 1));
  }
  Append(&out, int64_t{77});
  Append(&out, static_cast<uint64_t>(extra.size()));
  for (float e : extra) Append(&out, e);
  if (version >= 2) {
    Append(&out, static_cast<uint64_t>(render_cache.size()));
    out += render_cache;
  }
  Append(&out, Fnv1a(out));
  return out;
}

TEST(Checkpoint, RoundTripsEveryValueWithItsTypeAndShape) {
  const std::string path = (MakeTestTempDir() / "a.ckpt").string();
  SaveCheckpoint(path, Example());
  const Checkpoint back = LoadCheckpoint(path);
  EXPECT_EQ(back.version(), Checkpoint::kVersion);
  EXPECT_EQ(back.config_json(), Example().config_json());
  EXPECT_EQ(back.step(), 1234);
  EXPECT_EQ(back.Tensor("field.params", 3), Example().Tensor("field.params"));
  EXPECT_EQ(back.values().at("sampler.occupancy_density").shape, (std::vector<uint64_t>{2, 1, 2}));
  EXPECT_EQ(back.Tensor("sampler.occupancy_density"), Example().Tensor("sampler.occupancy_density"));
  EXPECT_EQ(back.Real("cameras.restart_progress"), 0.1 + 0.2) << "a real keeps every bit";
  EXPECT_EQ(back.Bytes("render.baked_grid"), Example().Bytes("render.baked_grid"));
  EXPECT_TRUE(back.Tensor("empty", 0).empty());
  EXPECT_EQ(SerializeCheckpoint(back), ReadFileToString(path)) << "written back byte for byte";
}

TEST(Checkpoint, NamesAMissingOrMistypedValue) {
  const Checkpoint c = Example();
  EXPECT_INPUT_ERROR(c.Tensor("cameras.params"), "has no cameras.params");
  EXPECT_INPUT_ERROR(c.Integer("field.params"), "field.params is a tensor, not an integer");
  EXPECT_INPUT_ERROR(c.Tensor("field.params", 4), "field.params has 3 values; the model configured here has 4");
  EXPECT_INPUT_ERROR(c.Bytes(Checkpoint::kStepKey), "step is an integer, not bytes");
  Checkpoint parts = Example();
  parts.RemovePrefix("field.");
  EXPECT_FALSE(parts.Has("field.params"));
  EXPECT_TRUE(parts.Has("sampler.occupancy_density"));
  EXPECT_THROW(parts.SetTensor("bad", {2, 2}, {1.0f}), std::invalid_argument) << "a shape that does not hold them";
}

// Versions 1 and 2 load, their parts under the legacy keys for the models to convert.
TEST(Checkpoint, ReadsVersionOneAndTwoFiles) {
  const std::string path = (MakeTestTempDir() / "old.ckpt").string();
  for (uint32_t version : {1u, 2u}) {
    WriteStringAtomically(path, LegacyFile(version, {1.0f, 2.0f}, {5.0f, 6.0f, 7.0f}, "cache"));
    const Checkpoint back = LoadCheckpoint(path);
    EXPECT_EQ(back.version(), version);
    EXPECT_EQ(back.config_json(), R"({"model": "fast"})");
    EXPECT_EQ(back.step(), 77);
    EXPECT_EQ(back.Tensor(Checkpoint::LegacyKeys::kParams), (std::vector<float>{1.0f, 2.0f}));
    EXPECT_EQ(back.Tensor(Checkpoint::LegacyKeys::kAdamM), (std::vector<float>{2.0f, 4.0f}));
    EXPECT_EQ(back.Tensor(Checkpoint::LegacyKeys::kAdamV), (std::vector<float>{3.0f, 6.0f}));
    EXPECT_EQ(back.Tensor(Checkpoint::LegacyKeys::kExtra), (std::vector<float>{5.0f, 6.0f, 7.0f}));
    EXPECT_EQ(back.Bytes(Checkpoint::LegacyKeys::kRenderCache), version == 1 ? "" : "cache")
        << "version 1 had no render cache";
  }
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
  corrupt[bytes.size() - 9] ^= 0x5a;  // the last byte of the last value
  WriteStringAtomically(path, corrupt);
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "checksum mismatch");

  // A value's type byte changed, with the checksum made to fit: named as the value's.
  std::string retyped = bytes.substr(0, bytes.size() - 8);
  const size_t key = retyped.find("field.params");
  ASSERT_NE(key, std::string::npos);
  retyped[key + std::string("field.params").size()] = 9;
  Append(&retyped, Fnv1a(retyped));
  WriteStringAtomically(path, retyped);
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "checkpoint value field.params has unknown type 9");

  std::string future = bytes;
  future[8] = 4;  // version 4
  WriteStringAtomically(path, future);
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "unsupported checkpoint version 4");

  WriteStringAtomically(path, "PK\x03\x04 a zip file, not ours");
  EXPECT_INPUT_ERROR(LoadCheckpoint(path), "not a checkpoint");
  EXPECT_INPUT_ERROR(LoadCheckpoint((dir / "missing.ckpt").string()), "file not found");
}

}  // namespace
}  // namespace nerf
