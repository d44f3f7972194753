#include "util/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "util/stop_request.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// Processes of process group `group` that still run: ended ones that their new parent has not
// reaped yet (zombies, state Z) do not count.
int RunningInGroup(pid_t group) {
  int running = 0;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    if (!std::getline(stat, line)) continue;
    const size_t name_end = line.rfind(')');  // the command name may hold spaces
    if (name_end == std::string::npos) continue;
    std::istringstream fields(line.substr(name_end + 2));
    char state = 0;
    long parent = 0, process_group = 0;
    fields >> state >> parent >> process_group;
    if (process_group == group && state != 'Z' && state != 'X') ++running;
  }
  return running;
}

// Whether every process of the group has ended within `seconds`: a SIGKILL is delivered when the
// process is next scheduled, so on a busy machine the group can show it running for a moment.
bool GroupEndsWithin(pid_t group, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (RunningInGroup(group) > 0) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

TEST(ChildProcess, ReportsTheExitStatusAsAShellDoes) {
  EXPECT_EQ(ChildProcess("exit 3", "test").Wait(), 3);
  EXPECT_EQ(ChildProcess("true", "test").Wait(), 0);
  EXPECT_EQ(ChildProcess("kill -9 $$", "test").Wait(), 128 + SIGKILL);
}

TEST(ChildProcess, FeedsItsInputAndSurvivesAChildThatStopsReading) {
  const fs::path dir = MakeTestTempDir();
  const fs::path file = dir / "copy.txt";
  {
    ChildProcess child("cat > '" + file.string() + "'", "cat", ChildProcess::Input::kPipe);
    const std::string text = "frame bytes\n";
    EXPECT_TRUE(child.Write(text.data(), text.size()));
    EXPECT_EQ(child.Wait(), 0);
  }
  std::ifstream in(file);
  std::stringstream read;
  read << in.rdbuf();
  EXPECT_EQ(read.str(), "frame bytes\n");

  // A child that exits without reading: writes fail, and no SIGPIPE ends this process.
  ChildProcess quitter("exit 0", "quitter", ChildProcess::Input::kPipe);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::vector<char> block(1 << 20, 'x');
  bool accepted = true;
  for (int k = 0; k < 8 && accepted; ++k) accepted = quitter.Write(block.data(), block.size());
  EXPECT_FALSE(accepted);
  EXPECT_EQ(quitter.Wait(), 0);
}

// A stop while waiting ends the child and what it started in the background, then throws.
TEST(ChildProcess, AStopEndsTheWholeGroupAndThrows) {
  ClearStopRequest();
  ChildProcess child("sleep 60 & sleep 60; wait", "sleepers");
  const pid_t group = child.pid();
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    RequestStop(SIGTERM);
  });
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(child.Wait(), Interrupted);
  stopper.join();
  ClearStopRequest();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  // No process of the group is left (the background sleep included).
  EXPECT_TRUE(GroupEndsWithin(group, 2.0)) << RunningInGroup(group) << " still running";
}

TEST(ChildProcess, DestroyingARunningChildEndsIt) {
  pid_t group = -1;
  {
    ChildProcess child("sleep 60", "sleeper");
    group = child.pid();
    // The shell, and the sleep once the shell has forked it (dash does not exec a -c command's
    // last command, so a moment later there are two).
    EXPECT_GE(RunningInGroup(group), 1);
  }
  EXPECT_TRUE(GroupEndsWithin(group, 2.0)) << RunningInGroup(group) << " still running";
}

TEST(ChildProcess, ShellQuoteKeepsAnyTextOneWord) {
  const fs::path file = MakeTestTempDir() / "out.txt";
  const std::string text = "it's a \"test\" with $HOME and `date` ü";
  EXPECT_EQ(ChildProcess("printf %s " + ShellQuote(text) + " > " + ShellQuote(file.string()), "printf").Wait(), 0);
  std::ifstream in(file);
  std::stringstream read;
  read << in.rdbuf();
  EXPECT_EQ(read.str(), text);
}

TEST(StopRequest, ExitCodeIsTheShells) {
  RequestStop(SIGTERM);
  EXPECT_TRUE(StopRequested());
  EXPECT_EQ(StopExitCode(), 143);
  RequestStop(SIGINT);
  EXPECT_EQ(StopExitCode(), 130);
  ClearStopRequest();
  EXPECT_FALSE(StopRequested());
}

}  // namespace
}  // namespace nerf
