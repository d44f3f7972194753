// A shell command run as a child process in a process group of its own.
//
// The group is what a stop (util/stop_request.h) ends: Ctrl-C in a terminal reaches only our
// process, which then ends the child and everything it started (colmap, ffmpeg) itself, so no
// child is left running and nothing partial is left unmarked. Waiting polls StopRequested().
#ifndef UTIL_CHILD_PROCESS_H_
#define UTIL_CHILD_PROCESS_H_

#include <sys/types.h>

#include <cstddef>
#include <string>

namespace nerf {

// `text` as one word of a POSIX shell command line: in single quotes, any ' in it escaped.
std::string ShellQuote(const std::string& text);

class ChildProcess {
 public:
  enum class Input { kNone, kPipe };  // kNone: stdin from /dev/null; kPipe: Write() feeds it

  // Starts `/bin/sh -c shell_command`. Throws InputError naming `what` when it cannot start.
  ChildProcess(const std::string& shell_command, const std::string& what, Input input = Input::kNone);
  ~ChildProcess();  // ends the group if it still runs
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Writes to the child's stdin (kPipe); false once the child no longer reads it.
  bool Write(const void* data, size_t size);

  // Closes the child's stdin and waits for it. Returns its status as a shell reports it (the exit
  // code, or 128 + the signal that ended it). When a stop is requested while it runs, ends the
  // group and throws Interrupted.
  int Wait();

  // SIGTERM to the group, SIGKILL after `grace_seconds`; waits for the child.
  void Terminate(double grace_seconds = 5);

  pid_t pid() const { return pid_; }

 private:
  void CloseInput();
  std::string what_;
  pid_t pid_ = -1;
  int input_fd_ = -1;
  bool running_ = false;
};

}  // namespace nerf

#endif  // UTIL_CHILD_PROCESS_H_
