#include "datasets/npy.h"

#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <regex>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;

uint32_t ReadLittleEndian(const std::string& bytes, size_t offset, int num_bytes) {
  uint32_t value = 0;
  for (int i = num_bytes - 1; i >= 0; --i) {
    value = (value << 8) | static_cast<unsigned char>(bytes[offset + i]);
  }
  return value;
}

// Finds the value text of `key` in the header dict, e.g. 'descr': '<f8' -> "'<f8'".
std::string DictValue(const std::string& header, const std::string& key, const std::string& name) {
  const std::regex pattern("['\"]" + key + "['\"]\\s*:\\s*(\\([^)]*\\)|'[^']*'|\"[^\"]*\"|True|False)");
  std::smatch match;
  if (!std::regex_search(header, match, pattern)) {
    throw InputError(StrCat(name, ": malformed .npy header, no '", key, "' entry in ", header));
  }
  return match[1].str();
}

}  // namespace

size_t NpyArray::size() const {
  size_t n = 1;
  for (size_t d : shape) n *= d;
  return n;
}

NpyArray ParseNpy(const std::string& bytes, const std::string& name) {
  CheckInput(bytes.size() >= kMagicSize + 2 && std::memcmp(bytes.data(), kMagic, kMagicSize) == 0,
             name, "not a .npy file (bad magic string)");
  const int major = static_cast<unsigned char>(bytes[6]);
  CheckInput(major >= 1 && major <= 3, name, "unsupported .npy format version ", major);
  const int length_bytes = major == 1 ? 2 : 4;
  const size_t preamble = kMagicSize + 2 + length_bytes;
  CheckInput(bytes.size() >= preamble, name, "truncated .npy header");
  const size_t header_length = ReadLittleEndian(bytes, kMagicSize + 2, length_bytes);
  CheckInput(bytes.size() >= preamble + header_length, name, "truncated .npy header (needs ",
             header_length, " bytes)");
  const std::string header = bytes.substr(preamble, header_length);

  NpyArray array;
  const std::string descr = DictValue(header, "descr", name);
  size_t item_size = 0;
  if (descr == "'<f8'" || descr == "\"<f8\"") {
    array.dtype = NpyDtype::kFloat64;
    item_size = 8;
  } else if (descr == "'<f4'" || descr == "\"<f4\"") {
    array.dtype = NpyDtype::kFloat32;
    item_size = 4;
  } else {
    throw InputError(StrCat(name, ": unsupported .npy dtype ", descr,
                            " (only little-endian float32 '<f4' and float64 '<f8')"));
  }
  CheckInput(DictValue(header, "fortran_order", name) == "False", name,
             "Fortran-order .npy arrays are not supported; save with C order");

  const std::string shape_text = DictValue(header, "shape", name);
  const std::regex number("\\d+");
  const size_t data_offset = preamble + header_length;
  const size_t max_count = (bytes.size() - data_offset) / item_size;  // what the file can hold
  size_t count = 1;
  for (auto it = std::sregex_iterator(shape_text.begin(), shape_text.end(), number);
       it != std::sregex_iterator(); ++it) {
    // Checked as they are read: a dimension or a product past 64 bits would wrap around.
    size_t dimension = 0;
    try {
      dimension = std::stoull(it->str());
    } catch (const std::out_of_range&) {
      throw InputError(StrCat(name, ": .npy shape ", shape_text, " has a dimension past 64 bits"));
    }
    array.shape.push_back(dimension);
    if (dimension != 0 && count > std::numeric_limits<size_t>::max() / dimension) {
      throw InputError(StrCat(name, ": .npy shape ", shape_text, " has more elements than 64 bits count"));
    }
    count *= dimension;
  }
  CheckInput(count <= max_count, name, "truncated .npy data: shape ", shape_text, " needs ", count, " values of ",
             item_size, " bytes, file has ", bytes.size() - data_offset, " bytes");
  array.data.resize(count);
  const char* data = bytes.data() + data_offset;
  for (size_t i = 0; i < count; ++i) {
    if (item_size == 8) {
      double v;
      std::memcpy(&v, data + 8 * i, 8);
      array.data[i] = v;
    } else {
      float v;
      std::memcpy(&v, data + 4 * i, 4);
      array.data[i] = v;
    }
  }
  return array;
}

NpyArray ReadNpy(const std::string& path) { return ParseNpy(ReadFileToString(path), path); }

std::string SerializeNpy(const NpyArray& array) {
  std::string shape = "(";
  for (size_t i = 0; i < array.shape.size(); ++i) {
    shape += std::to_string(array.shape[i]) + (array.shape.size() == 1 ? "," : "");
    if (i + 1 < array.shape.size()) shape += ", ";
  }
  shape += ")";
  const bool is_double = array.dtype == NpyDtype::kFloat64;
  std::string header = StrCat("{'descr': '", is_double ? "<f8" : "<f4",
                              "', 'fortran_order': False, 'shape': ", shape, ", }");
  // Pad with spaces so that magic + version + length + header is a multiple of 64, ending in '\n'.
  const int major = header.size() + 11 > 65535 ? 2 : 1;
  const size_t preamble = kMagicSize + 2 + (major == 1 ? 2 : 4);
  const size_t total = (preamble + header.size() + 1 + 63) / 64 * 64;
  header.append(total - preamble - header.size() - 1, ' ');
  header += '\n';

  std::string out(kMagic, kMagicSize);
  out += static_cast<char>(major);
  out += static_cast<char>(0);
  const uint32_t length = static_cast<uint32_t>(header.size());
  for (int i = 0; i < (major == 1 ? 2 : 4); ++i) out += static_cast<char>((length >> (8 * i)) & 0xff);
  out += header;
  for (double v : array.data) {
    if (is_double) {
      out.append(reinterpret_cast<const char*>(&v), 8);
    } else {
      const float f = static_cast<float>(v);
      out.append(reinterpret_cast<const char*>(&f), 4);
    }
  }
  return out;
}

void WriteNpy(const std::string& path, const NpyArray& array) {
  if (array.data.size() != array.size()) {
    throw std::invalid_argument(StrCat(path, ": npy data size does not match its shape"));
  }
  WriteStringAtomically(path, SerializeNpy(array));
}

}  // namespace nerf
