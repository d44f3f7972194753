#include "nerf/core/checkpoint.h"

#include <cstring>
#include <limits>
#include <utility>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {

constexpr char kMagic[8] = {'N', 'E', 'R', 'F', 'C', 'K', 'P', 'T'};
constexpr uint32_t kMaxRank = 8;

uint64_t Fnv1a(const char* data, size_t size) {
  uint64_t hash = 1469598103934665603ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= 1099511628211ull;
  }
  return hash;
}

template <typename V>
void Append(std::string* out, const V& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(V));
}

const char* TypeName(CheckpointValue::Type type) {
  switch (type) {
    case CheckpointValue::Type::kTensor:
      return "a tensor";
    case CheckpointValue::Type::kInteger:
      return "an integer";
    case CheckpointValue::Type::kReal:
      return "a real number";
    case CheckpointValue::Type::kBytes:
      return "bytes";
  }
  return "an unknown type";
}

class Reader {
 public:
  Reader(const std::string& bytes, const std::string& path) : bytes_(bytes), path_(path) {}
  template <typename V>
  V Read() {
    V value;
    Need(sizeof(V));
    std::memcpy(&value, bytes_.data() + offset_, sizeof(V));
    offset_ += sizeof(V);
    return value;
  }
  void ReadFloats(uint64_t n, std::vector<float>* out) {
    CheckInput(n <= remaining() / sizeof(float), path_, "truncated checkpoint (claims ", n, " values, ", remaining(),
               " bytes left)");
    out->resize(n);
    if (n > 0) std::memcpy(out->data(), bytes_.data() + offset_, n * sizeof(float));
    offset_ += n * sizeof(float);
  }
  std::string ReadString(uint64_t n) {
    Need(n);
    std::string s = bytes_.substr(offset_, n);
    offset_ += n;
    return s;
  }
  size_t offset() const { return offset_; }
  size_t remaining() const { return bytes_.size() - offset_; }

 private:
  void Need(uint64_t n) {
    CheckInput(n <= remaining(), path_, "truncated checkpoint (", bytes_.size(), " bytes, needs more than ", offset_,
               " + ", n, ")");
  }
  const std::string& bytes_;
  const std::string& path_;
  size_t offset_ = 0;
};

// Versions 1 and 2: configuration, parameters and moments, step, model state, (2:) render cache.
void ParseLegacyBody(Reader* reader, uint32_t version, Checkpoint* checkpoint) {
  checkpoint->SetBytes(Checkpoint::kConfigKey, reader->ReadString(reader->Read<uint64_t>()));
  const uint64_t n = reader->Read<uint64_t>();
  for (const char* key :
       {Checkpoint::LegacyKeys::kParams, Checkpoint::LegacyKeys::kAdamM, Checkpoint::LegacyKeys::kAdamV}) {
    std::vector<float> values;
    reader->ReadFloats(n, &values);
    checkpoint->SetTensor(key, values.data(), values.size());
  }
  checkpoint->SetInteger(Checkpoint::kStepKey, reader->Read<int64_t>());
  std::vector<float> extra;
  reader->ReadFloats(reader->Read<uint64_t>(), &extra);
  checkpoint->SetTensor(Checkpoint::LegacyKeys::kExtra, extra.data(), extra.size());
  std::string render_cache;
  if (version >= 2) render_cache = reader->ReadString(reader->Read<uint64_t>());
  checkpoint->SetBytes(Checkpoint::LegacyKeys::kRenderCache, std::move(render_cache));
}

CheckpointValue ParseValue(Reader* reader, const std::string& key, const std::string& path) {
  CheckpointValue value;
  const uint8_t type = reader->Read<uint8_t>();
  CheckInput(type >= 1 && type <= 4, path, "checkpoint value ", key, " has unknown type ", int{type});
  value.type = static_cast<CheckpointValue::Type>(type);
  switch (value.type) {
    case CheckpointValue::Type::kTensor: {
      const uint32_t rank = reader->Read<uint32_t>();
      CheckInput(rank <= kMaxRank, path, "checkpoint tensor ", key, " has rank ", rank);
      uint64_t count = 1;
      for (uint32_t d = 0; d < rank; ++d) {
        const uint64_t dim = reader->Read<uint64_t>();
        CheckInput(dim == 0 || count <= std::numeric_limits<uint64_t>::max() / dim, path, "checkpoint tensor ", key,
                   " has too many values");
        count *= dim;
        value.shape.push_back(dim);
      }
      reader->ReadFloats(count, &value.floats);
      break;
    }
    case CheckpointValue::Type::kInteger:
      value.integer = reader->Read<int64_t>();
      break;
    case CheckpointValue::Type::kReal:
      value.real = reader->Read<double>();
      break;
    case CheckpointValue::Type::kBytes:
      value.bytes = reader->ReadString(reader->Read<uint64_t>());
      break;
  }
  return value;
}

}  // namespace

void Checkpoint::SetTensor(const std::string& key, std::vector<uint64_t> shape, std::vector<float> values) {
  uint64_t count = 1;
  for (uint64_t dim : shape) count *= dim;
  if (shape.size() > kMaxRank || count != values.size()) {
    throw std::invalid_argument("checkpoint tensor " + key + ": its shape does not hold its values");
  }
  CheckpointValue& value = values_[key];
  value = CheckpointValue();
  value.type = CheckpointValue::Type::kTensor;
  value.shape = std::move(shape);
  value.floats = std::move(values);
}

void Checkpoint::SetTensor(const std::string& key, const float* values, size_t n) {
  SetTensor(key, {n}, std::vector<float>(values, values + n));
}

void Checkpoint::SetInteger(const std::string& key, int64_t v) {
  CheckpointValue& value = values_[key];
  value = CheckpointValue();
  value.type = CheckpointValue::Type::kInteger;
  value.integer = v;
}

void Checkpoint::SetReal(const std::string& key, double v) {
  CheckpointValue& value = values_[key];
  value = CheckpointValue();
  value.type = CheckpointValue::Type::kReal;
  value.real = v;
}

void Checkpoint::SetBytes(const std::string& key, std::string v) {
  CheckpointValue& value = values_[key];
  value = CheckpointValue();
  value.type = CheckpointValue::Type::kBytes;
  value.bytes = std::move(v);
}

const CheckpointValue& Checkpoint::Find(const std::string& key, CheckpointValue::Type type) const {
  const auto it = values_.find(key);
  CheckInput(it != values_.end(), "checkpoint", "has no ", key);
  CheckInput(it->second.type == type, "checkpoint", key, " is ", TypeName(it->second.type), ", not ", TypeName(type));
  return it->second;
}

const std::vector<float>& Checkpoint::Tensor(const std::string& key) const {
  return Find(key, CheckpointValue::Type::kTensor).floats;
}

const std::vector<float>& Checkpoint::Tensor(const std::string& key, size_t n) const {
  const std::vector<float>& values = Tensor(key);
  CheckInput(values.size() == n, "checkpoint", key, " has ", values.size(), " values; the model configured here has ",
             n);
  return values;
}

int64_t Checkpoint::Integer(const std::string& key) const { return Find(key, CheckpointValue::Type::kInteger).integer; }

double Checkpoint::Real(const std::string& key) const { return Find(key, CheckpointValue::Type::kReal).real; }

const std::string& Checkpoint::Bytes(const std::string& key) const {
  return Find(key, CheckpointValue::Type::kBytes).bytes;
}

void Checkpoint::RemovePrefix(const std::string& prefix) {
  for (auto it = values_.lower_bound(prefix);
       it != values_.end() && it->first.compare(0, prefix.size(), prefix) == 0;) {
    it = values_.erase(it);
  }
}

std::string SerializeCheckpoint(const Checkpoint& checkpoint) {
  std::string out(kMagic, sizeof(kMagic));
  Append(&out, Checkpoint::kVersion);
  Append(&out, static_cast<uint64_t>(checkpoint.values().size()));
  for (const auto& [key, value] : checkpoint.values()) {
    Append(&out, static_cast<uint32_t>(key.size()));
    out += key;
    Append(&out, static_cast<uint8_t>(value.type));
    switch (value.type) {
      case CheckpointValue::Type::kTensor:
        Append(&out, static_cast<uint32_t>(value.shape.size()));
        for (uint64_t dim : value.shape) Append(&out, dim);
        // (An empty vector's data() may be null, which append may not take.)
        if (!value.floats.empty()) {
          out.append(reinterpret_cast<const char*>(value.floats.data()), value.floats.size() * sizeof(float));
        }
        break;
      case CheckpointValue::Type::kInteger:
        Append(&out, value.integer);
        break;
      case CheckpointValue::Type::kReal:
        Append(&out, value.real);
        break;
      case CheckpointValue::Type::kBytes:
        Append(&out, static_cast<uint64_t>(value.bytes.size()));
        out += value.bytes;
        break;
    }
  }
  Append(&out, Fnv1a(out.data(), out.size()));
  return out;
}

void SaveCheckpoint(const std::string& path, const Checkpoint& checkpoint) {
  WriteStringAtomically(path, SerializeCheckpoint(checkpoint));
}

uint64_t CheckpointChecksum(const std::string& body) { return Fnv1a(body.data(), body.size()); }

Checkpoint LoadCheckpoint(const std::string& path) { return ParseCheckpoint(ReadFileToString(path), path); }

Checkpoint ParseCheckpoint(const std::string& bytes, const std::string& path) {
  CheckInput(bytes.size() >= sizeof(kMagic) && std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) == 0, path,
             "not a checkpoint of this program (bad magic)");
  Reader reader(bytes, path);
  reader.ReadString(sizeof(kMagic));
  const uint32_t version = reader.Read<uint32_t>();
  CheckInput(version >= 1 && version <= Checkpoint::kVersion, path, "unsupported checkpoint version ", version);
  Checkpoint checkpoint;
  checkpoint.version_ = version;
  if (version < 3) {
    ParseLegacyBody(&reader, version, &checkpoint);
  } else {
    const uint64_t n = reader.Read<uint64_t>();
    // Each value takes at least its key length and type: 5 bytes.
    CheckInput(n <= reader.remaining() / 5, path, "truncated checkpoint (claims ", n, " values)");
    std::string previous;
    for (uint64_t k = 0; k < n; ++k) {
      const std::string key = reader.ReadString(reader.Read<uint32_t>());
      CheckInput(!key.empty() && (k == 0 || key > previous), path, "corrupt checkpoint (value ", k, " has key \"", key,
                 "\", out of order or repeated)");
      checkpoint.values_[key] = ParseValue(&reader, key, path);
      previous = key;
    }
  }
  const size_t body = reader.offset();
  const uint64_t checksum = reader.Read<uint64_t>();
  CheckInput(checksum == Fnv1a(bytes.data(), body), path, "corrupt checkpoint (checksum mismatch)");
  CheckInput(reader.remaining() == 0, path, "corrupt checkpoint (trailing bytes)");
  return checkpoint;
}

}  // namespace nerf
