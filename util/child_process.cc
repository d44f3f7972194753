#include "util/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "util/error.h"
#include "util/stop_request.h"

extern char** environ;

namespace nerf {
namespace {

int ShellStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

}  // namespace

std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

ChildProcess::ChildProcess(const std::string& shell_command, const std::string& what, Input input) : what_(what) {
  // A socket rather than a pipe: send() with MSG_NOSIGNAL fails with EPIPE where a pipe would
  // raise SIGPIPE in the whole process once the child stops reading.
  int sockets[2] = {-1, -1};
  if (input == Input::kPipe && socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sockets) != 0) {
    throw InputError(StrCat(what, ": cannot start (", std::strerror(errno), ")"));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (input == Input::kPipe) {
    posix_spawn_file_actions_adddup2(&actions, sockets[1], STDIN_FILENO);
  } else {
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  }
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  posix_spawnattr_setpgroup(&attributes, 0);  // a group of its own, led by the child
  sigset_t defaults, empty;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGINT);
  sigaddset(&defaults, SIGTERM);
  sigaddset(&defaults, SIGPIPE);
  posix_spawnattr_setsigdefault(&attributes, &defaults);
  sigemptyset(&empty);
  posix_spawnattr_setsigmask(&attributes, &empty);
  const char* argv[] = {"sh", "-c", shell_command.c_str(), nullptr};
  const int error = posix_spawn(&pid_, "/bin/sh", &actions, &attributes, const_cast<char**>(argv), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (input == Input::kPipe) {
    close(sockets[1]);
    input_fd_ = sockets[0];
  }
  if (error != 0) {
    CloseInput();
    throw InputError(StrCat(what, ": cannot start (", std::strerror(error), ")"));
  }
  running_ = true;
}

ChildProcess::~ChildProcess() {
  if (running_) Terminate();
  CloseInput();
}

void ChildProcess::CloseInput() {
  if (input_fd_ >= 0) close(input_fd_);
  input_fd_ = -1;
}

bool ChildProcess::Write(const void* data, size_t size) {
  const char* bytes = static_cast<const char*>(data);
  while (size > 0 && input_fd_ >= 0) {
    const ssize_t written = send(input_fd_, bytes, size, MSG_NOSIGNAL);
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) return false;
    bytes += written;
    size -= static_cast<size_t>(written);
  }
  return size == 0;
}

int ChildProcess::Wait() {
  CloseInput();
  while (running_) {
    int status = 0;
    const pid_t done = waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      running_ = false;
      // Whatever the shell started and left behind in the group goes with it.
      kill(-pid_, SIGTERM);
      return ShellStatus(status);
    }
    if (done < 0 && errno != EINTR) {
      running_ = false;
      return 1;
    }
    if (StopRequested()) {
      Terminate();
      throw Interrupted(StrCat(what_, " stopped"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 1;
}

void ChildProcess::Terminate(double grace_seconds) {
  if (!running_) return;
  CloseInput();
  kill(-pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_seconds);
  int status = 0;
  while (waitpid(pid_, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(-pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // The shell may have ended before what it started; the group still names them.
  kill(-pid_, SIGKILL);
  running_ = false;
}

}  // namespace nerf
