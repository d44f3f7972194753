// What every fuzz target shares: the libFuzzer entry point, and the rule for what counts as a bug.
//
// A parser of user files may refuse its input, with an InputError that names the file and the
// problem: that is the expected outcome for nearly every input. Anything else (another exception,
// a crash, a sanitizer report, a broken invariant) is a bug the fuzzer stops at.
#ifndef FUZZ_FUZZ_TARGET_H_
#define FUZZ_FUZZ_TARGET_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "util/error.h"

// Fails the run where a parsed result breaks what the parser promises.
#define FUZZ_CHECK(condition)                                                          \
  do {                                                                                 \
    if (!(condition)) {                                                                \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                    \
    }                                                                                  \
  } while (0)

// Defines LLVMFuzzerTestOneInput running `body(const std::string& bytes)`, refusals allowed.
#define NERF_FUZZ_TARGET(body)                                                     \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {       \
    const std::string bytes(reinterpret_cast<const char*>(data), size);            \
    try {                                                                          \
      body(bytes);                                                                 \
    } catch (const nerf::InputError&) {                                            \
    }                                                                              \
    return 0;                                                                      \
  }

#endif  // FUZZ_FUZZ_TARGET_H_
