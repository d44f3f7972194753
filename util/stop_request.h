// A stop asked for by SIGINT (Ctrl-C) or SIGTERM.
//
// Long work polls StopRequested() between units (training steps, frames, video frames, COLMAP
// stages) and ends cleanly: it saves or removes what is partial, says so, and the command exits
// with 128 + the signal's number, as a shell reports a process its signal ended. A second signal
// ends the process at once.
#ifndef UTIL_STOP_REQUEST_H_
#define UTIL_STOP_REQUEST_H_

#include <atomic>
#include <string>

#include "util/error.h"

namespace nerf {

std::atomic<bool>& StopRequested();

// The signal that asked for the stop (SIGINT or SIGTERM); 0 when none did.
int StopSignal();

// 128 + StopSignal() (130 for Ctrl-C, 143 for SIGTERM); 130 when no signal is recorded.
int StopExitCode();

// Routes SIGINT and SIGTERM to StopRequested(). Call once, early in main.
void InstallStopHandler();

// Sets the stop as the signal `signal_number` would (for tests).
void RequestStop(int signal_number);
void ClearStopRequest();

// Thrown where a stop ends work that cannot finish; the message says what was kept or removed.
class Interrupted : public InputError {
 public:
  explicit Interrupted(const std::string& message) : InputError(message) {}
};

}  // namespace nerf

#endif  // UTIL_STOP_REQUEST_H_
