#include "util/folder_lock.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {

TEST(FolderLock, OneHolderAtATimeAndNoneAfterItsProcessDies) {
  const std::filesystem::path dir = MakeTestTempDir();
  {
    const FolderLock first(dir.string(), "nerf train");
    try {
      const FolderLock second(dir.string(), "nerf run");
      ADD_FAILURE() << "a second lock was granted";
    } catch (const InputError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(dir.string() + ": another process is writing into this folder (nerf train, pid " +
                             std::to_string(getpid()) + ")"),
                std::string::npos)
          << message;
    }
  }
  // Released with its holder.
  { const FolderLock again(dir.string(), "nerf train"); }
  // A process that dies holding it (no destructor runs) leaves the folder free.
  const pid_t child = fork();
  if (child == 0) {
    new FolderLock(dir.string(), "child");
    _exit(0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  const FolderLock after(dir.string(), "nerf train");
}

}  // namespace
}  // namespace nerf
