#include "core/huge_pages.h"

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

namespace pf {
namespace {

size_t page_rounded(size_t bytes) {
  constexpr size_t kPage = 4096;
  return (bytes + kPage - 1) / kPage * kPage;
}

// A 2 MB-aligned anonymous mapping of len bytes (a multiple of 4 KB), advised as huge pages. Maps
// 2 MB more than needed, then unmaps the head and the tail around the aligned block: mmap itself
// promises only 4 KB alignment, and a huge page must start on a 2 MB boundary.
void* map_aligned(size_t len) {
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

// Slots of one size in a shared mapping: handed out in address order (so a capture's probes fill
// its huge pages one after another), freed ones reused first.
struct Region {
  char* base;
  size_t slot, slots, next = 0, live = 0;
  std::vector<char*> free;
};
constexpr size_t kRegionBytes = size_t(32) << 20;
constexpr size_t kSlotGrain = size_t(64) << 10;

std::mutex g_regions_mutex;
// Never destroyed: a static object's probes may be freed after this file's statics are gone.
std::vector<Region>& regions() {
  static auto* r = new std::vector<Region>;
  return *r;
}

void* pooled_allocate(size_t bytes) {
  const size_t slot = (bytes + kSlotGrain - 1) / kSlotGrain * kSlotGrain;
  std::lock_guard lock(g_regions_mutex);
  for (Region& r : regions()) {
    if (r.slot != slot) continue;
    if (!r.free.empty()) {
      char* p = r.free.back();
      r.free.pop_back();
      ++r.live;
      return p;
    }
    if (r.next < r.slots) return ++r.live, r.base + slot * r.next++;
  }
  Region r{static_cast<char*>(map_aligned(kRegionBytes)), slot, kRegionBytes / slot, 0, 0, {}};
  r.next = r.live = 1;
  regions().push_back(std::move(r));
  return regions().back().base;
}

void pooled_deallocate(void* p) noexcept {
  std::lock_guard lock(g_regions_mutex);
  auto& rs = regions();
  for (size_t i = 0; i < rs.size(); ++i) {
    Region& r = rs[i];
    char* c = static_cast<char*>(p);
    if (c < r.base || c >= r.base + kRegionBytes) continue;
    if (--r.live == 0) {
      munmap(r.base, kRegionBytes);
      rs.erase(rs.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      r.free.push_back(c);
    }
    return;
  }
}

}  // namespace

void* huge_page_allocate(size_t bytes) {
  if (bytes < kPooledMinBytes) return ::operator new(bytes);
  if (bytes < kHugePageBytes) return pooled_allocate(bytes);
  return map_aligned(page_rounded(bytes));
}

void huge_page_deallocate(void* p, size_t bytes) noexcept {
  if (!p) return;
  if (bytes < kPooledMinBytes) return ::operator delete(p);
  if (bytes < kHugePageBytes) return pooled_deallocate(p);
  munmap(p, page_rounded(bytes));
}

}  // namespace pf
