// Running the `nerf` executable from tests and reading what it printed.
#ifndef TESTS_CLI_HELPERS_H_
#define TESTS_CLI_HELPERS_H_

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace nerf {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

inline CommandResult RunCommand(const std::string& command) {
  CommandResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// Starts `sh -c command` without waiting for it (the caller signals and waits on the pid); -1 if
// fork failed.
inline pid_t StartInBackground(const std::string& command) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// Processes still running (zombies do not count) whose command line mentions `text`.
inline int RunningProcessesMentioning(const std::string& text) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    std::ifstream cmdline(entry.path() / "cmdline", std::ios::binary), stat(entry.path() / "stat");
    std::string arguments((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>()), line;
    for (char& c : arguments) c = c == '\0' ? ' ' : c;  // the arguments are NUL-separated
    if (arguments.find(text) == std::string::npos || !std::getline(stat, line)) continue;
    const size_t name_end = line.rfind(')');
    if (name_end != std::string::npos && name_end + 2 < line.size() && line[name_end + 2] != 'Z') ++count;
  }
  return count;
}

inline std::string NerfBinary() { return std::string(NERF_BINARY_DIR) + "/nerf"; }

}  // namespace nerf

#endif  // TESTS_CLI_HELPERS_H_
