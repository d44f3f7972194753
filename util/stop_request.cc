#include "util/stop_request.h"

#include <csignal>

namespace nerf {
namespace {

std::atomic<int> stop_signal{0};

extern "C" void OnStopSignal(int signal_number) {
  if (StopRequested().exchange(true)) {
    // The second Ctrl-C: the user does not want to wait for a clean stop.
    std::signal(signal_number, SIG_DFL);
    std::raise(signal_number);
    return;
  }
  stop_signal.store(signal_number);
}

}  // namespace

std::atomic<bool>& StopRequested() {
  static std::atomic<bool> stop{false};
  return stop;
}

int StopSignal() { return stop_signal.load(); }

int StopExitCode() { return 128 + (StopSignal() != 0 ? StopSignal() : SIGINT); }

void InstallStopHandler() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

void RequestStop(int signal_number) {
  stop_signal.store(signal_number);
  StopRequested().store(true);
}

void ClearStopRequest() {
  StopRequested().store(false);
  stop_signal.store(0);
}

}  // namespace nerf
