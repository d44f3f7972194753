// Errors raised for bad user input (missing files, malformed data, contradictory options).
//
// Library code throws InputError with a message that names the file (or option) and the problem; the
// command line catches it, prints it and exits non-zero. Programming errors stay asserts.
#ifndef UTIL_ERROR_H_
#define UTIL_ERROR_H_

#include <sstream>
#include <stdexcept>
#include <string>

namespace nerf {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// Builds "path: problem" messages from stream-style arguments.
template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}

// Throws InputError("<path>: <message parts>") when `condition` is false.
template <typename... Args>
void CheckInput(bool condition, const std::string& path, const Args&... message) {
  if (!condition) throw InputError(StrCat(path, ": ", message...));
}

}  // namespace nerf

#endif  // UTIL_ERROR_H_
