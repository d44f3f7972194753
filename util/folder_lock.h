// One writer per output folder. Two `nerf train` or `nerf run` into one folder would overwrite each
// other's checkpoints, so the second is refused while the first holds the folder.
//
// The claim is an flock() on FOLDER/.nerf.lock, held for the object's life. The kernel drops it
// when the process ends, however it ends (a crash, SIGKILL), so a dead process never keeps a
// folder; the file itself stays behind, unlocked, and says which process last held it.
#ifndef UTIL_FOLDER_LOCK_H_
#define UTIL_FOLDER_LOCK_H_

#include <string>

namespace nerf {

class FolderLock {
 public:
  // `folder` must exist. Throws InputError naming the folder and the holder's pid and command
  // where another process (or another FolderLock of this one) holds it.
  FolderLock(const std::string& folder, const std::string& command);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace nerf

#endif  // UTIL_FOLDER_LOCK_H_
