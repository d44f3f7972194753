// Atomic output files: write to a temporary file beside the target, then rename over it.
//
// A reader (or a user after Ctrl-C) sees either the old file or the complete new one, never a
// half-written file. The temporary keeps the target's extension so that libraries that pick a format
// from the file name (OpenImageIO) still do the right thing.
#ifndef UTIL_ATOMIC_FILE_H_
#define UTIL_ATOMIC_FILE_H_

#include <functional>
#include <string>

namespace nerf {

// Calls write(temp_path) and renames temp_path to `path` if it returns normally. On an exception the
// temporary is removed and the exception propagates; `path` is untouched.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& temp_path)>& write);

// Writes `contents` to `path` atomically.
void WriteStringAtomically(const std::string& path, const std::string& contents);

// Reads a whole file; throws InputError naming the file if it cannot be read.
std::string ReadFileToString(const std::string& path);

}  // namespace nerf

#endif  // UTIL_ATOMIC_FILE_H_
