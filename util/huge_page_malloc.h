// Transparent huge pages for every malloc of the process (images, sample buffers, Eigen matrices).
//
// Debian's default THP mode is "madvise": memory gets 2 MiB pages only where a program asks. Page
// faults on 4 KiB pages are expensive under the hypervisors we run on (docs/EVIDENCE.md).
// glibc asks for huge pages for its own heap when the tunable glibc.malloc.hugetlb=1 is set, but it
// reads tunables only at process start, so the process re-executes itself once with it set.
#ifndef UTIL_HUGE_PAGE_MALLOC_H_
#define UTIL_HUGE_PAGE_MALLOC_H_

#include <unistd.h>

#include <cstdlib>
#include <string>

namespace nerf {

// Returns only if the tunable is already set (or NERF_NO_HUGE_PAGES is), or if re-executing
// failed; then the process goes on as it is.
inline void ReexecWithHugePageMalloc(char** argv) {
  if (std::getenv("NERF_NO_HUGE_PAGES")) return;
  const char* current = std::getenv("GLIBC_TUNABLES");
  std::string tunables = current ? current : "";
  if (tunables.find("glibc.malloc.hugetlb") != std::string::npos) return;
  tunables += tunables.empty() ? "glibc.malloc.hugetlb=1" : ":glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
}

}  // namespace nerf

#endif  // UTIL_HUGE_PAGE_MALLOC_H_
