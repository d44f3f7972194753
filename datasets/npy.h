// Reading and writing NumPy .npy arrays (format versions 1.0, 2.0 and 3.0).
//
// Supported: little-endian float32 ('<f4') and float64 ('<f8') in C order, any rank. Values are held as
// double in memory whatever the file stores. Anything else (Fortran order, other dtypes, a header that
// does not parse, fewer data bytes than the shape needs) is rejected with an InputError that names the
// file and the problem.
#ifndef DATASETS_NPY_H_
#define DATASETS_NPY_H_

#include <cstddef>
#include <string>
#include <vector>

namespace nerf {

enum class NpyDtype { kFloat32, kFloat64 };

struct NpyArray {
  std::vector<size_t> shape;
  std::vector<double> data;  // row-major (C order)
  NpyDtype dtype = NpyDtype::kFloat64;  // as stored in the file

  size_t size() const;
  // Element (i, j) of a 2-D array.
  double at(size_t i, size_t j) const { return data[i * shape[1] + j]; }
};

// Parses .npy bytes; `name` is used in error messages.
NpyArray ParseNpy(const std::string& bytes, const std::string& name);
NpyArray ReadNpy(const std::string& path);

// Serialises to version 1.0 (2.0 if the header needs it), storing values as `array.dtype`.
std::string SerializeNpy(const NpyArray& array);
// Writes atomically (temporary file + rename).
void WriteNpy(const std::string& path, const NpyArray& array);

}  // namespace nerf

#endif  // DATASETS_NPY_H_
