// sphdem — an allocator for the large buffers that a build frees and allocates again (the fluid
// pack's neighbour masks, the candidates and cell orders of a build or a re-sort).
//
// Through malloc, freeing such a buffer raised glibc's mmap threshold to its size, so that the next
// ones came from the heap's top and left holes there when freed: a 300k-particle dam break held
// 3 MB more resident memory than it used (VmHWM 150.3 MB against 147.2 MB with the threshold held
// fixed). Mapped and unmapped directly, a large buffer gives its pages back when freed and does not
// move malloc's threshold. Small ones go to operator new.
//
// A buffer of 2 MiB or more is mapped at a 2 MiB boundary and offered transparent huge pages
// (madvise, the mode Debian's kernels default to). Each of its pages is faulted in at the first
// write after a build allocates it, and on a virtual machine a fault of a 4 KiB page cost about
// 2 us: 20 MB written after a fresh mapping took 42 ms with small pages against 1.6 ms with huge
// ones, and a 300k-particle dam break's neighbour structure rebuild (its masks, candidates and
// orders allocated anew) spent 31 of its 70 ms on two threads in those faults.
#pragma once
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

// (not under AddressSanitizer, which sees only what operator new hands out)
#if (defined(__unix__) || defined(__APPLE__)) && !defined(__SANITIZE_ADDRESS__)
#include <sys/mman.h>
#include <unistd.h>
#define SPHDEM_HAVE_MMAP 1
#endif

namespace sphdem {

template <class T>
struct LargeAllocator {
  using value_type = T;
  static constexpr std::size_t kMapped = std::size_t{1} << 20;  // bytes from which a buffer is mapped
  LargeAllocator() = default;
  template <class U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}
  static constexpr std::size_t kHuge = std::size_t{1} << 21;  // a transparent huge page
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    const std::size_t bytes = n * sizeof(T);
#ifdef SPHDEM_HAVE_MMAP
    if (bytes >= kMapped) {
      // (from 2 MiB: mapped with a huge page's room more, the ends outside an aligned start cut off,
      // so that the buffer begins on a huge page; deallocate unmaps what is left, [p, p + bytes))
      const bool huge = bytes >= kHuge && bytes <= static_cast<std::size_t>(-1) - kHuge;
      const std::size_t len = huge ? bytes + kHuge : bytes;
      void* p = mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      if (!huge) return static_cast<T*>(p);
      const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(p);
      const std::uintptr_t b = (a + kHuge - 1) & ~static_cast<std::uintptr_t>(kHuge - 1);
      const std::uintptr_t end = a + len, used = b + round_page(bytes);
      if (b > a) munmap(p, b - a);
      if (end > used) munmap(reinterpret_cast<void*>(used), end - used);
#ifdef MADV_HUGEPAGE
      madvise(reinterpret_cast<void*>(b), bytes, MADV_HUGEPAGE);  // (advice: without it, small pages)
#endif
      return reinterpret_cast<T*>(b);
    }
#endif
    return static_cast<T*>(::operator new(bytes));
  }
  void deallocate(T* p, std::size_t n) noexcept {
#ifdef SPHDEM_HAVE_MMAP
    const std::size_t bytes = n * sizeof(T);
    if (bytes >= kMapped) {
      munmap(p, bytes);
      return;
    }
#else
    (void)n;
#endif
    ::operator delete(p);
  }
  template <class U>
  bool operator==(const LargeAllocator<U>&) const noexcept { return true; }
  // bytes rounded up to whole pages of the system's size (a mapping's extent)
  static std::size_t round_page(std::size_t bytes) {
#ifdef SPHDEM_HAVE_MMAP
    static const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    return (bytes + page - 1) / page * page;
#else
    return bytes;
#endif
  }
  template <class U>
  bool operator!=(const LargeAllocator<U>&) const noexcept { return false; }
};

template <class T>
using big_vector = std::vector<T, LargeAllocator<T>>;

// Frees v's buffer (clear() keeps it).
template <class V>
inline void release(V& v) {
  V().swap(v);
}

}  // namespace sphdem
