// Running the `nerf` executable from tests and reading what it printed.
#ifndef TESTS_CLI_HELPERS_H_
#define TESTS_CLI_HELPERS_H_

#include <sys/wait.h>

#include <array>
#include <cstdio>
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

inline std::string NerfBinary() { return std::string(NERF_BINARY_DIR) + "/nerf"; }

}  // namespace nerf

#endif  // TESTS_CLI_HELPERS_H_
