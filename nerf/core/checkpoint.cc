#include "nerf/core/checkpoint.h"

#include <cstring>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {

constexpr char kMagic[8] = {'N', 'E', 'R', 'F', 'C', 'K', 'P', 'T'};
constexpr uint32_t kVersion = 2;  // 2: the render cache after the extra state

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
  void ReadFloats(size_t n, std::vector<float>* out) {
    Need(n * sizeof(float));
    out->resize(n);
    std::memcpy(out->data(), bytes_.data() + offset_, n * sizeof(float));
    offset_ += n * sizeof(float);
  }
  std::string ReadString(size_t n) {
    Need(n);
    std::string s = bytes_.substr(offset_, n);
    offset_ += n;
    return s;
  }
  size_t offset() const { return offset_; }

 private:
  void Need(size_t n) {
    CheckInput(offset_ + n <= bytes_.size(), path_, "truncated checkpoint (", bytes_.size(),
               " bytes, needs more than ", offset_ + n, ")");
  }
  const std::string& bytes_;
  const std::string& path_;
  size_t offset_ = 0;
};

}  // namespace

void SaveCheckpoint(const std::string& path, const Checkpoint& checkpoint) {
  const size_t n = checkpoint.params.size();
  if (checkpoint.adam_m.size() != n || checkpoint.adam_v.size() != n) {
    throw std::invalid_argument("checkpoint optimiser state does not match the parameter count");
  }
  std::string out(kMagic, sizeof(kMagic));
  Append(&out, kVersion);
  Append(&out, static_cast<uint64_t>(checkpoint.config_json.size()));
  out += checkpoint.config_json;
  Append(&out, static_cast<uint64_t>(n));
  for (const std::vector<float>* v : {&checkpoint.params, &checkpoint.adam_m, &checkpoint.adam_v}) {
    out.append(reinterpret_cast<const char*>(v->data()), n * sizeof(float));
  }
  Append(&out, checkpoint.step);
  Append(&out, static_cast<uint64_t>(checkpoint.extra.size()));
  out.append(reinterpret_cast<const char*>(checkpoint.extra.data()), checkpoint.extra.size() * sizeof(float));
  Append(&out, static_cast<uint64_t>(checkpoint.render_cache.size()));
  out += checkpoint.render_cache;
  Append(&out, Fnv1a(out.data(), out.size()));
  WriteStringAtomically(path, out);
}

uint64_t CheckpointChecksum(const std::string& body) { return Fnv1a(body.data(), body.size()); }

Checkpoint LoadCheckpoint(const std::string& path) { return ParseCheckpoint(ReadFileToString(path), path); }

Checkpoint ParseCheckpoint(const std::string& bytes, const std::string& path) {
  CheckInput(bytes.size() >= sizeof(kMagic) && std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) == 0,
             path, "not a checkpoint of this program (bad magic)");
  Reader reader(bytes, path);
  reader.ReadString(sizeof(kMagic));
  const uint32_t version = reader.Read<uint32_t>();
  CheckInput(version == 1 || version == kVersion, path, "unsupported checkpoint version ", version);
  Checkpoint checkpoint;
  checkpoint.config_json = reader.ReadString(reader.Read<uint64_t>());
  const uint64_t n = reader.Read<uint64_t>();
  CheckInput(n <= bytes.size() / sizeof(float), path, "truncated checkpoint (claims ", n,
             " parameters)");
  reader.ReadFloats(n, &checkpoint.params);
  reader.ReadFloats(n, &checkpoint.adam_m);
  reader.ReadFloats(n, &checkpoint.adam_v);
  checkpoint.step = reader.Read<int64_t>();
  const uint64_t n_extra = reader.Read<uint64_t>();
  CheckInput(n_extra <= bytes.size() / sizeof(float), path, "truncated checkpoint (claims ", n_extra,
             " state values)");
  reader.ReadFloats(n_extra, &checkpoint.extra);
  if (version >= 2) {
    const uint64_t n_render = reader.Read<uint64_t>();
    CheckInput(n_render <= bytes.size(), path, "truncated checkpoint (claims ", n_render, " bytes of render cache)");
    checkpoint.render_cache = reader.ReadString(n_render);
  }
  const size_t body = reader.offset();
  const uint64_t checksum = reader.Read<uint64_t>();
  CheckInput(checksum == Fnv1a(bytes.data(), body), path,
             "corrupt checkpoint (checksum mismatch)");
  CheckInput(reader.offset() == bytes.size(), path, "corrupt checkpoint (trailing bytes)");
  return checkpoint;
}

}  // namespace nerf
