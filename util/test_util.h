// Helpers for tests: a fresh temporary folder per test, and where the data lives.
#ifndef UTIL_TEST_UTIL_H_
#define UTIL_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace nerf {

// An empty folder named after the running test, under the system temp dir.
inline std::filesystem::path MakeTestTempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              (std::string("nerf_test_") + info->test_suite_name() + "_" + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

#ifdef NERF_SHARED_DATA_DIR
// ../shared/data of the checkout (full scenes); tests that need it skip when it is absent.
inline std::string SharedDataDir() { return NERF_SHARED_DATA_DIR; }
#define NERF_REQUIRE_SHARED_DATA()                                                 \
  if (!std::filesystem::is_directory(::nerf::SharedDataDir())) {                  \
    GTEST_SKIP() << "shared data not found at " << ::nerf::SharedDataDir();       \
  }
#endif
#ifdef NERF_DATASETS_DIR
inline std::string EmbeddedDataDir() { return NERF_DATASETS_DIR; }
#endif

// Expects `statement` to throw InputError whose message contains `text`.
#define EXPECT_INPUT_ERROR(statement, text)                                           \
  do {                                                                                \
    try {                                                                             \
      statement;                                                                      \
      ADD_FAILURE() << "expected InputError containing '" << (text) << "'";           \
    } catch (const ::nerf::InputError& e) {                                           \
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();     \
    }                                                                                 \
  } while (0)

}  // namespace nerf

#endif  // UTIL_TEST_UTIL_H_
