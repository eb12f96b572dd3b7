#include "core/allocator.h"

#include <malloc.h>

namespace pf {

void keep_freed_memory() {
  // 32 MB is the largest mmap threshold glibc accepts on 64-bit; setting it also turns off the
  // dynamic threshold, so the trim threshold below stays as given.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // A per-thread heap is 64 MB: a pad that large keeps every one of them mapped (allocator.h).
  mallopt(M_TOP_PAD, 64 << 20);
}

}  // namespace pf
