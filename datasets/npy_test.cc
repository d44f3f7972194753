#include "datasets/npy.h"

#include <gtest/gtest.h>

#include "util/atomic_file.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {

// A .npy file assembled by hand for format version `major`, as NumPy writes it.
std::string HandMadeNpy(int major, const std::string& dict, const std::string& data) {
  std::string header = dict;
  const size_t preamble = major == 1 ? 10 : 12;
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(major);
  out += '\0';
  const uint32_t n = header.size();
  for (size_t i = 0; i < preamble - 8; ++i) out += static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}

std::string Doubles(std::initializer_list<double> values) {
  std::string out;
  for (double v : values) out.append(reinterpret_cast<const char*>(&v), 8);
  return out;
}

TEST(Npy, RoundTripsFloat64AndFloat32) {
  for (NpyDtype dtype : {NpyDtype::kFloat64, NpyDtype::kFloat32}) {
    NpyArray array;
    array.dtype = dtype;
    array.shape = {2, 3};
    array.data = {1.0, -2.5, 3.25, 1e-3, 7.0, 0.0};
    const std::string path = (MakeTestTempDir() / "a.npy").string();
    WriteNpy(path, array);
    const NpyArray back = ReadNpy(path);
    EXPECT_EQ(back.shape, array.shape);
    EXPECT_EQ(back.dtype, dtype);
    for (size_t i = 0; i < array.data.size(); ++i) {
      EXPECT_EQ(back.data[i], dtype == NpyDtype::kFloat64 ? array.data[i]
                                                          : static_cast<float>(array.data[i]));
    }
    // Header padded to a multiple of 64 bytes, as NumPy requires for alignment.
    EXPECT_EQ((SerializeNpy(array).size() - array.data.size() * (dtype == NpyDtype::kFloat64 ? 8 : 4)) % 64, 0u);
  }
}

TEST(Npy, RoundTripsOneDimensionalAndScalarShapes) {
  NpyArray vector;
  vector.shape = {3};
  vector.data = {1, 2, 3};
  EXPECT_EQ(ParseNpy(SerializeNpy(vector), "v").shape, std::vector<size_t>{3});
  NpyArray scalar;
  scalar.shape = {};
  scalar.data = {4.5};
  const NpyArray back = ParseNpy(SerializeNpy(scalar), "s");
  EXPECT_TRUE(back.shape.empty());
  EXPECT_EQ(back.data, std::vector<double>{4.5});
}

TEST(Npy, ReadsHeaderVersions1To3) {
  for (int major : {1, 2, 3}) {
    const NpyArray array = ParseNpy(
        HandMadeNpy(major, "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }",
                    Doubles({0.5, 2.0})),
        "hand");
    EXPECT_EQ(array.shape, std::vector<size_t>{2}) << "version " << major;
    EXPECT_EQ(array.data, (std::vector<double>{0.5, 2.0}));
  }
}

TEST(Npy, RejectsMalformedFiles) {
  const std::string good = HandMadeNpy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }",
                                       Doubles({1, 2, 3, 4}));
  EXPECT_INPUT_ERROR(ParseNpy("not numpy at all", "f.npy"), "f.npy: not a .npy file");
  EXPECT_INPUT_ERROR(ParseNpy(good.substr(0, good.size() - 5), "f.npy"), "truncated .npy data");
  EXPECT_INPUT_ERROR(ParseNpy(good.substr(0, 30), "f.npy"), "truncated .npy header");
  EXPECT_INPUT_ERROR(ParseNpy(good.substr(0, 8), "f.npy"), "f.npy");
  EXPECT_INPUT_ERROR(
      ParseNpy(HandMadeNpy(1, "{'descr': '<i8', 'fortran_order': False, 'shape': (1,), }",
                           Doubles({1})),
               "f.npy"),
      "unsupported .npy dtype");
  EXPECT_INPUT_ERROR(
      ParseNpy(HandMadeNpy(1, "{'descr': '<f8', 'fortran_order': True, 'shape': (1,), }",
                           Doubles({1})),
               "f.npy"),
      "Fortran-order");
  EXPECT_INPUT_ERROR(ParseNpy(HandMadeNpy(1, "{'descr': '<f8', 'shape': (1,), }", Doubles({1})),
                              "f.npy"),
                     "no 'fortran_order' entry");
  std::string bad_version = good;
  bad_version[6] = 9;
  EXPECT_INPUT_ERROR(ParseNpy(bad_version, "f.npy"), "unsupported .npy format version 9");
  EXPECT_INPUT_ERROR(ReadNpy("/no/such/file.npy"), "/no/such/file.npy: file not found");
}

TEST(Npy, ReadsTheReferenceFernPoses) {
  NERF_REQUIRE_SHARED_DATA();
  const NpyArray array = ReadNpy(SharedDataDir() + "/fern/poses_bounds.npy");
  EXPECT_EQ(array.shape, (std::vector<size_t>{20, 17}));
  EXPECT_EQ(array.dtype, NpyDtype::kFloat64);
}

}  // namespace
}  // namespace nerf
