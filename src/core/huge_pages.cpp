#include "core/huge_pages.h"

#include <sys/mman.h>

#include <cstdint>

namespace pf {
namespace {

size_t page_rounded(size_t bytes) {
  constexpr size_t kPage = 4096;
  return (bytes + kPage - 1) / kPage * kPage;
}

}  // namespace

void* huge_page_allocate(size_t bytes) {
  if (bytes < kHugePageBytes) return ::operator new(bytes);
  // Map 2 MB more than needed, then unmap the head and the tail around the aligned block: mmap
  // itself promises only 4 KB alignment, and a huge page must start on a 2 MB boundary.
  const size_t len = page_rounded(bytes);
  void* raw = mmap(nullptr, len + kHugePageBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto start = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t aligned = (start + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
  if (aligned > start) munmap(raw, aligned - start);
  const size_t tail = start + len + kHugePageBytes - (aligned + len);
  if (tail) munmap(reinterpret_cast<void*>(aligned + len), tail);
  void* p = reinterpret_cast<void*>(aligned);
  madvise(p, len, MADV_HUGEPAGE);  // advice only: without THP the block stays in 4 KB pages
  return p;
}

void huge_page_deallocate(void* p, size_t bytes) noexcept {
  if (!p) return;
  if (bytes < kHugePageBytes) return ::operator delete(p);
  munmap(p, page_rounded(bytes));
}

}  // namespace pf
