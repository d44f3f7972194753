// The README's commands are ones the program takes: every `build/nerf` command in its fenced blocks
// names a subcommand that exists and only flags that subcommand's --help lists, every --set key is
// an option of the registry, and every script or file it runs exists; docs/OPTIONS.md's tables are
// the program's.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_helpers.h"
#include "util/atomic_file.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// The lines inside ``` blocks, each split at "&&" into commands.
std::vector<std::string> FencedCommands(const std::string& markdown) {
  std::vector<std::string> commands;
  std::istringstream in(markdown);
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) {
      inside = !inside;
      continue;
    }
    if (!inside) continue;
    for (size_t from = 0;;) {
      const size_t to = line.find("&&", from);
      commands.push_back(line.substr(from, to == std::string::npos ? std::string::npos : to - from));
      if (to == std::string::npos) break;
      from = to + 2;
    }
  }
  return commands;
}

std::vector<std::string> Words(const std::string& command) {
  std::istringstream in(command);
  std::vector<std::string> words;
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

TEST(Readme, EveryCommandNamesWhatExists) {
  const std::string readme = ReadFileToString(std::string(NERF_SOURCE_DIR) + "/README.md");
  const std::string options = RunCommand(NerfBinary() + " options").output;
  std::map<std::string, std::string> help;  // subcommand -> its --help
  int nerf_commands = 0;
  for (const std::string& command : FencedCommands(readme)) {
    const std::vector<std::string> words = Words(command);
    if (words.empty()) continue;
    if (words[0] == "bash") {
      EXPECT_TRUE(fs::exists(fs::path(NERF_SOURCE_DIR) / words[1])) << command;
      continue;
    }
    if (words[0] != "build/nerf") continue;
    ++nerf_commands;
    ASSERT_GE(words.size(), 2u) << command;
    const std::string& subcommand = words[1];
    if (!help.count(subcommand)) {
      const CommandResult r = RunCommand(NerfBinary() + " " + subcommand + " --help");
      ASSERT_EQ(r.exit_code, 0) << "no subcommand '" << subcommand << "': " << command << "\n" << r.output;
      help[subcommand] = r.output;
    }
    for (size_t i = 2; i < words.size(); ++i) {
      const std::string& word = words[i];
      if (word.rfind("--", 0) == 0) {
        EXPECT_NE(help[subcommand].find(word), std::string::npos)
            << "nerf " << subcommand << " has no flag " << word << ": " << command;
      }
      if (word == "--set" && i + 1 < words.size()) {
        const std::string key = words[i + 1].substr(0, words[i + 1].find('='));
        EXPECT_NE(options.find("\n" + key + " = "), std::string::npos) << "no option " << key << ": " << command;
      }
      if (i == 2 && word.rfind("datasets/", 0) == 0) {
        EXPECT_TRUE(fs::exists(fs::path(NERF_SOURCE_DIR) / word)) << command;
      }
    }
  }
  EXPECT_GE(nerf_commands, 8);
}

// docs/OPTIONS.md's generated part is what `nerf options --markdown` prints: every training option
// with the presets that set it, and every flag of every subcommand as the parser holds it.
TEST(OptionsDoc, GeneratedPartIsWhatNerfOptionsPrints) {
  const std::string doc = ReadFileToString(std::string(NERF_SOURCE_DIR) + "/docs/OPTIONS.md");
  const CommandResult r = RunCommand(NerfBinary() + " options --markdown");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const size_t from = doc.find("<!-- options table: nerf options --markdown -->");
  ASSERT_NE(from, std::string::npos);
  EXPECT_EQ(doc.substr(from), r.output) << "regenerate docs/OPTIONS.md's tail with: build/nerf options --markdown";
  for (const char* command : {"run", "poses", "train", "eval", "render", "export", "options"}) {
    EXPECT_NE(r.output.find(std::string("### nerf ") + command + "\n"), std::string::npos) << command;
  }
}

}  // namespace
}  // namespace nerf
