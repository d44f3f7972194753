// An allocator for large, randomly accessed buffers (hash tables, their gradients and Adam moments):
// 2 MiB aligned and marked for transparent huge pages, so that random reads do not miss the TLB on
// every access. Where the kernel's THP mode is "madvise" (Debian's default) this is what enables
// them; elsewhere the advice is harmless.
#ifndef UTIL_HUGE_PAGE_ALLOCATOR_H_
#define UTIL_HUGE_PAGE_ALLOCATOR_H_

#include <sys/mman.h>

#include <cstdlib>
#include <new>
#include <vector>

namespace nerf {

template <typename T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(size_t n) {
    constexpr size_t kHugePage = size_t{2} << 20;
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugePage) {
      void* p = std::malloc(bytes == 0 ? 1 : bytes);
      if (!p) throw std::bad_alloc();
      return static_cast<T*>(p);
    }
    const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, rounded);
    if (!p) throw std::bad_alloc();
    madvise(p, rounded, MADV_HUGEPAGE);
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t) { std::free(p); }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
  template <typename U>
  bool operator!=(const HugePageAllocator<U>&) const { return false; }
};

using FloatBuffer = std::vector<float, HugePageAllocator<float>>;

}  // namespace nerf

#endif  // UTIL_HUGE_PAGE_ALLOCATOR_H_
