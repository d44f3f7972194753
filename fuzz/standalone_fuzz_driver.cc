// A stand-in for libFuzzer where the compiler has none (g++, the default build): it runs every file
// of the corpus folders given, then mutates them at random until -max_total_time seconds pass.
// It takes libFuzzer's command line (the flags it does not know are ignored), so that one ctest
// command serves both builds. Without coverage feedback it finds less; libFuzzer (clang, NERF_FUZZ)
// is the real search, this keeps the corpus and the regression inputs tested on every build.
//
// Before each input runs it is written to crash-<target>.bin in the working folder, and removed
// when the run ends: after a crash that file holds the input that caused it.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// One random edit of libFuzzer's kinds: flip, set, insert, erase, copy a chunk, splice another input.
std::string Mutate(std::string input, const std::vector<std::string>& corpus, std::mt19937_64& random) {
  auto below = [&](size_t n) { return n == 0 ? size_t{0} : static_cast<size_t>(random() % n); };
  static const uint8_t kInteresting[] = {0, 1, 0x7f, 0x80, 0xff, '0', '9', '-', '.', 'e', '"', '[', '{', ','};
  switch (below(7)) {
    case 0:
      if (!input.empty()) input[below(input.size())] ^= static_cast<char>(1u << below(8));
      break;
    case 1:
      if (!input.empty()) input[below(input.size())] = static_cast<char>(kInteresting[below(sizeof(kInteresting))]);
      break;
    case 2:
      input.insert(below(input.size() + 1), 1, static_cast<char>(random()));
      break;
    case 3:
      if (!input.empty()) input.erase(below(input.size()), 1 + below(std::min<size_t>(16, input.size())));
      break;
    case 4:
      if (!input.empty()) {
        const size_t from = below(input.size()), length = 1 + below(std::min<size_t>(32, input.size() - from));
        input.insert(below(input.size() + 1), input.substr(from, length));
      }
      break;
    case 5: {
      const std::string& other = corpus[below(corpus.size())];
      if (!other.empty()) input = input.substr(0, below(input.size() + 1)) + other.substr(below(other.size()));
      break;
    }
    default:  // a 4- or 8-byte integer overwritten with an extreme value
      if (input.size() >= 8) {
        const uint64_t values[] = {0, ~uint64_t{0}, 0x7fffffffffffffffULL, 0x80000000ULL, 0xffffffffULL, 1ULL << 40};
        const uint64_t value = values[below(6)];
        std::memcpy(&input[below(input.size() - 7)], &value, below(2) ? 4 : 8);
      }
  }
  return input.size() > (1u << 20) ? input.substr(0, 1u << 20) : input;
}

}  // namespace

int main(int argc, char** argv) {
  double max_seconds = 0;
  uint64_t seed = 1;
  std::vector<std::string> corpus;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("-max_total_time=", 0) == 0) {
      max_seconds = std::stod(arg.substr(16));
    } else if (arg.rfind("-seed=", 0) == 0) {
      seed = std::stoull(arg.substr(6));
    } else if (arg[0] != '-' && fs::is_directory(arg)) {
      for (const auto& entry : fs::directory_iterator(arg)) {
        if (entry.is_regular_file()) corpus.push_back(ReadAll(entry.path()));
      }
    } else if (arg[0] != '-' && fs::is_regular_file(arg)) {
      corpus.push_back(ReadAll(arg));
    }
  }
  if (corpus.empty()) corpus.push_back("");
  const std::string crash_file = "crash-" + fs::path(argv[0]).filename().string() + ".bin";
  auto run = [&](const std::string& input) {
    std::ofstream(crash_file, std::ios::binary) << input;
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size());
  };
  for (const std::string& input : corpus) run(input);
  std::mt19937_64 random(seed);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(max_seconds);
  size_t executions = corpus.size();
  while (std::chrono::steady_clock::now() < end) {
    std::string input = corpus[random() % corpus.size()];
    const int edits = 1 + static_cast<int>(random() % 8);
    for (int k = 0; k < edits; ++k) input = Mutate(std::move(input), corpus, random);
    run(input);
    ++executions;
  }
  fs::remove(crash_file);
  std::printf("standalone fuzz driver: %zu inputs (%zu from the corpus) in %.0f s, no crash\n", executions,
              corpus.size(), max_seconds);
  return 0;
}
