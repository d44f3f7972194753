#include "sfm/colmap_runner.h"

#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>
#include <unistd.h>

#include "util/child_process.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

void ColmapOptions::Check() const {
  if (max_image_size < 100) throw InputError("colmap max_image_size must be >= 100");
  if (max_num_features < 100) throw InputError("colmap max_num_features must be >= 100");
  if (first_octave < -1 || first_octave > 2) throw InputError("colmap first_octave must be in [-1, 2]");
  if (max_num_orientations < 1 || max_num_orientations > 4) {
    throw InputError("colmap max_num_orientations must be in [1, 4]");
  }
  if (vocab_tree_words < 16 || vocab_tree_iterations < 1) {
    throw InputError("colmap vocab_tree_words must be >= 16 and vocab_tree_iterations >= 1");
  }
  if (retrieval_neighbours < 1 || sequential_overlap < 1 || loop_detection_period < 1 || loop_detection_images < 1) {
    throw InputError("colmap retrieval and sequential matching counts must be >= 1");
  }
}

void CheckColmapAvailable(const std::string& executable) {
  const std::string command = StrCat(executable, " help > /dev/null 2>&1");
  const int status = std::system(command.c_str());
  if (status != 0) {
    throw InputError(StrCat("'", executable, "' does not run: install COLMAP with: apt-get install colmap"));
  }
}

namespace {

// Runs `command` (stdout and stderr to `log_path`), printing progress from lines matching `pattern`
// ((done)/(total) as groups 1 and 2).
void RunStage(const std::string& name, const std::string& command, const std::string& log_path,
              const std::regex& pattern, size_t total_hint) {
  const std::string full = StrCat("QT_QPA_PLATFORM=offscreen ", command, " > ", ShellQuote(log_path), " 2>&1");
  const auto start = std::chrono::steady_clock::now();
  ChildProcess colmap(full, StrCat("COLMAP ", name));
  // Follow the log while the stage runs.
  std::thread follower;
  std::atomic<bool> done{false};
  follower = std::thread([&] {
    size_t offset = 0;
    std::string last, printed;
    const bool tty = isatty(STDERR_FILENO);
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      std::ifstream log(log_path);
      if (!log) continue;
      log.seekg(offset);
      std::string line;
      while (std::getline(log, line)) {
        offset += line.size() + 1;
        std::smatch match;
        if (std::regex_search(line, match, pattern)) last = StrCat(match[1].str(), "/", match.size() > 2 && match[2].matched ? match[2].str() : std::to_string(total_hint));
      }
      if (!last.empty() && (tty || last != printed)) {
        printed = last;
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::fprintf(stderr, "%s[colmap %s] %s  %.0f s%s", isatty(STDERR_FILENO) ? "\r\033[K" : "", name.c_str(),
                     last.c_str(), elapsed, isatty(STDERR_FILENO) ? "" : "\n");
      }
    }
  });
  int status = 1;
  try {
    status = colmap.Wait();
  } catch (const Interrupted&) {
    done = true;
    follower.join();
    std::fprintf(stderr, "%s[colmap %s] stopped\n", isatty(STDERR_FILENO) ? "\r\033[K" : "", name.c_str());
    throw ColmapInterrupted(name);
  }
  done = true;
  follower.join();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "%s[colmap %s] done in %.1f s\n", isatty(STDERR_FILENO) ? "\r\033[K" : "", name.c_str(), elapsed);
  if (status != 0) {
    throw ColmapStageError(name, StrCat("COLMAP ", name, " failed; see ", log_path));
  }
}

}  // namespace

std::vector<ColmapStageReport> RunColmap(const std::string& image_dir, size_t n_images, const std::string& matcher,
                                         const std::string& work_dir, const ColmapOptions& options) {
  options.Check();
  CheckColmapAvailable(options.executable);
  fs::create_directories(work_dir);
  const std::string database = (fs::path(work_dir) / "database.db").string();
  const std::string sparse = (fs::path(work_dir) / "sparse").string();
  fs::remove(database);
  fs::remove_all(sparse);
  fs::create_directories(sparse);
  const int threads = options.num_threads > 0 ? options.num_threads : static_cast<int>(std::thread::hardware_concurrency());
  const std::string exe = ShellQuote(options.executable);
  std::vector<ColmapStageReport> reports;
  auto timed = [&](const std::string& name, const std::string& command, const std::regex& pattern) {
    const auto start = std::chrono::steady_clock::now();
    RunStage(name, command, (fs::path(work_dir) / (name + ".log")).string(), pattern, n_images);
    reports.push_back({name, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()});
  };
  timed("feature_extractor",
        StrCat(exe, " feature_extractor --database_path ", ShellQuote(database), " --image_path ", ShellQuote(image_dir),
               " --ImageReader.single_camera 1 --ImageReader.camera_model ", options.camera_model,
               " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads ", threads,
               " --SiftExtraction.max_image_size ", options.max_image_size,
               " --SiftExtraction.max_num_features ", options.max_num_features,
               " --SiftExtraction.first_octave ", options.first_octave,
               " --SiftExtraction.max_num_orientations ", options.max_num_orientations),
        std::regex(R"(Processed file \[(\d+)/(\d+)\])"));
  const std::string vocab_tree = (fs::path(work_dir) / "vocab_tree.bin").string();
  if (matcher == "sequential" || matcher == "vocab_tree") {
    timed("vocab_tree_builder",
          StrCat(exe, " vocab_tree_builder --database_path ", ShellQuote(database), " --vocab_tree_path ", ShellQuote(vocab_tree),
                 " --num_visual_words ", options.vocab_tree_words, " --num_iterations ",
                 options.vocab_tree_iterations, " --branching 64"),
          std::regex(R"(Indexing image \[(\d+)/(\d+))"));
  }
  std::string matching_options;
  if (matcher == "sequential") {
    matching_options = StrCat(" --SequentialMatching.overlap ", options.sequential_overlap,
                              " --SequentialMatching.loop_detection 1 --SequentialMatching.vocab_tree_path ",
                              ShellQuote(vocab_tree), " --SequentialMatching.loop_detection_period ",
                              options.loop_detection_period, " --SequentialMatching.loop_detection_num_images ",
                              options.loop_detection_images);
  } else if (matcher == "vocab_tree") {
    matching_options = StrCat(" --VocabTreeMatching.vocab_tree_path ", ShellQuote(vocab_tree),
                              " --VocabTreeMatching.num_images ", options.retrieval_neighbours);
  } else if (matcher != "exhaustive") {
    throw InputError(StrCat("colmap matcher: expected exhaustive, sequential or vocab_tree, got '", matcher, "'"));
  }
  timed(matcher + "_matcher",
        StrCat(exe, " ", matcher, "_matcher --database_path ", ShellQuote(database),
               " --SiftMatching.use_gpu 0 --SiftMatching.num_threads ", threads, matching_options),
        std::regex(R"(Matching (?:block|image) \[(\d+)/(\d+))"));
  timed("mapper",
        StrCat(exe, " mapper --database_path ", ShellQuote(database), " --image_path ", ShellQuote(image_dir),
               " --output_path ", ShellQuote(sparse), " --Mapper.num_threads ", threads,
               " --Mapper.init_min_tri_angle 4 --Mapper.extract_colors 0"),
        std::regex(R"(Registering image #\d+ \((\d+)\))"));
  return reports;
}

}  // namespace nerf
