#pragma once
// Memory for large buffers that are written once, whole, right after they are allocated (a probe's
// decoded pixels). Why: on this project's VMs a first-touch page fault costs microseconds, and a
// probe of 2048x1024 halves is 3072 of them (`probefield build --no-indirect` on 81 such probes:
// load+decode 4.4-4.9 s in 4 KB pages, 3.8-3.9 s in huge ones). Blocks of 2 MB or more are mapped
// on a 2 MB boundary and advised as transparent huge pages (madvise(MADV_HUGEPAGE)), so the kernel
// can back them with 2 MB pages: one fault where there were 512. Where the kernel has THP off, the
// advice does nothing and the memory is ordinary pages. Blocks from 256 KB up to 2 MB (probes of
// 512x256 to 1024x512: a 512x256 float probe was 384 faults, 0.6 s of an 81-probe load against 0.4 s
// with glibc's heap in huge pages) are slots of shared 32 MB regions mapped and advised the same
// way, one region list per slot size, a region unmapped when its last slot is freed. Smaller blocks
// come from operator new.
#include <cstddef>
#include <new>

namespace pf {

constexpr size_t kHugePageBytes = size_t(2) << 20;
constexpr size_t kPooledMinBytes = size_t(256) << 10;  // smallest block placed in a shared region

void* huge_page_allocate(size_t bytes);             // throws std::bad_alloc
void huge_page_deallocate(void* p, size_t bytes) noexcept;  // bytes as allocated

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(size_t n) { return static_cast<T*>(huge_page_allocate(n * sizeof(T))); }
  void deallocate(T* p, size_t n) noexcept { huge_page_deallocate(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
};

}  // namespace pf
