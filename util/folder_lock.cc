#include "util/folder_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace nerf {

FolderLock::FolderLock(const std::string& folder, const std::string& command) {
  const std::string path = (std::filesystem::path(folder) / ".nerf.lock").string();
  fd_ = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(StrCat(path, ": cannot create the folder's lock file (", std::strerror(errno), ")"));
  if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    close(fd_);
    fd_ = -1;
    if (error != EWOULDBLOCK) throw InputError(StrCat(path, ": cannot lock it (", std::strerror(error), ")"));
    std::ifstream in(path);
    std::stringstream holder;
    holder << in.rdbuf();
    std::string who = holder.str();
    while (!who.empty() && (who.back() == '\n' || who.back() == ' ')) who.pop_back();
    throw InputError(StrCat(folder, ": another process is writing into this folder (", who.empty() ? "unknown" : who,
                            "); wait for it to finish, or give another output folder"));
  }
  const std::string who = StrCat(command, ", pid ", getpid(), "\n");
  if (ftruncate(fd_, 0) != 0 || write(fd_, who.data(), who.size()) != static_cast<ssize_t>(who.size())) {
    // Only the message for a later refusal is lost; the lock holds.
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) close(fd_);  // closing drops the flock
}

}  // namespace nerf
