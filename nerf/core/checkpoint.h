// Checkpoints: named, typed values that the parts of a model write and read back, beside the
// effective configuration (JSON) and the step count.
//
// Each value is a float32 tensor of a stated shape, an integer, a real number or bytes, under a key
// that names its owner ("field.params", "sampler.occupancy_density", "cameras.adam_step", ...; the
// common keys are kConfigKey and kStepKey). A reader asks for a key with the type (and for a tensor
// the size) it expects, and is told by name what is wrong otherwise; a key that is not there means a
// file written before that value existed, never a guess from another value's length.
//
// File layout, version 3 (little-endian): "NERFCKPT", u32 version, u64 number of values, then per
// value in key order: u32 key length, key bytes, u8 type (1 tensor, 2 integer, 3 real, 4 bytes), and
//   tensor:  u32 rank, rank x u64 dimensions, their product x float32
//   integer: i64;   real: float64;   bytes: u64 length, the bytes;
// then the u64 FNV-1a checksum of all preceding bytes. Written atomically; a truncated or corrupt
// file is rejected with a clear error.
//
// Versions 1 and 2 (before named values) stored the configuration, one flat block of parameters
// with Adam's two moments, the step, a list of floats the model laid out, and (from 2) a render
// cache. They still load: their parts come back under kLegacyKeys' names, for the models to convert
// (nerf/models/fast/fast_model_state.cc).
#ifndef NERF_CORE_CHECKPOINT_H_
#define NERF_CORE_CHECKPOINT_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace nerf {

struct CheckpointValue {
  enum class Type : uint8_t { kTensor = 1, kInteger = 2, kReal = 3, kBytes = 4 };
  Type type = Type::kBytes;
  std::vector<uint64_t> shape;  // kTensor: its dimensions, whose product is floats.size()
  std::vector<float> floats;    // kTensor
  int64_t integer = 0;          // kInteger
  double real = 0;              // kReal
  std::string bytes;            // kBytes
};

class Checkpoint {
 public:
  static constexpr const char* kConfigKey = "config";  // bytes: the run's configuration and metadata (JSON)
  static constexpr const char* kStepKey = "step";      // integer: training steps taken
  // What a version 1 or 2 file held, under these keys: its parameter block and Adam's moments
  // (tensors), its model state list (a tensor) and its render cache (bytes).
  struct LegacyKeys {
    static constexpr const char* kParams = "legacy.params";
    static constexpr const char* kAdamM = "legacy.adam_m";
    static constexpr const char* kAdamV = "legacy.adam_v";
    static constexpr const char* kExtra = "legacy.extra";
    static constexpr const char* kRenderCache = "legacy.render_cache";
  };

  void SetTensor(const std::string& key, std::vector<uint64_t> shape, std::vector<float> values);
  void SetTensor(const std::string& key, const float* values, size_t n);  // a vector of n values
  void SetInteger(const std::string& key, int64_t value);
  void SetReal(const std::string& key, double value);
  void SetBytes(const std::string& key, std::string value);

  bool Has(const std::string& key) const { return values_.count(key) > 0; }
  // The value at `key`, which must be there with that type; Tensor(key, n) also needs n values.
  // Otherwise they throw InputError naming the key, what it holds and what was expected.
  const std::vector<float>& Tensor(const std::string& key) const;
  const std::vector<float>& Tensor(const std::string& key, size_t n) const;
  int64_t Integer(const std::string& key) const;
  double Real(const std::string& key) const;
  const std::string& Bytes(const std::string& key) const;

  // The common values: the configuration JSON and the step (throw when missing, as above).
  const std::string& config_json() const { return Bytes(kConfigKey); }
  int64_t step() const { return Integer(kStepKey); }
  // Every key with a given prefix removed, so that a part writes its values afresh.
  void RemovePrefix(const std::string& prefix);

  const std::map<std::string, CheckpointValue>& values() const { return values_; }
  // The format version the file was read from (kVersion for a checkpoint made here).
  uint32_t version() const { return version_; }
  static constexpr uint32_t kVersion = 3;

 private:
  friend Checkpoint ParseCheckpoint(const std::string& bytes, const std::string& path);
  const CheckpointValue& Find(const std::string& key, CheckpointValue::Type type) const;
  std::map<std::string, CheckpointValue> values_;
  uint32_t version_ = kVersion;
};

void SaveCheckpoint(const std::string& path, const Checkpoint& checkpoint);
// Throws InputError naming the file: missing, not a checkpoint, truncated, or checksum mismatch.
Checkpoint LoadCheckpoint(const std::string& path);
// The same from the file's bytes; `path` names it in errors.
Checkpoint ParseCheckpoint(const std::string& bytes, const std::string& path);
// The bytes SaveCheckpoint writes.
std::string SerializeCheckpoint(const Checkpoint& checkpoint);
// The checksum a file ends with: FNV-1a of all the bytes before it.
uint64_t CheckpointChecksum(const std::string& body);

}  // namespace nerf

#endif  // NERF_CORE_CHECKPOINT_H_
