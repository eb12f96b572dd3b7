#pragma once
// Process-wide allocator tuning for the command-line tools (CLI, benchmarks, tests).
//
// OpenCV's SIFT pyramids, image decodes and per-cluster buffers allocate and free blocks of one to a
// few megabytes many times per probe. glibc returns such blocks to the OS (mmap for large blocks,
// trimming of the per-thread heaps), and on a virtual machine every first touch of a fresh page
// then costs a fault of several microseconds: measured, a third to a half of `build`'s time on
// two_lights (features 4.0 s -> 1.5 s with the blocks kept, output byte-identical). keep_freed_memory()
// keeps blocks up to 32 MB inside the heap and lets up to 1 GB of freed memory stay mapped for reuse.
// The trim threshold does not cover a whole per-thread heap (64 MB): glibc unmaps one as soon as it
// is entirely free, unless the top pad it must keep would not fit in the heap before it. A 64 MB pad
// never fits, so the heaps stay. At 2048x1024 a face's SIFT pyramid spans such heaps, and every
// face faulted them in again: features 10.8-11.0 s -> 8.6 s on 81 probes, same bytes.
// The Python module does not call it (it would change the host interpreter's allocator).
namespace pf {

void keep_freed_memory();

}  // namespace pf
