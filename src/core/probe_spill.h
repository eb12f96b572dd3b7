#pragma once
// A capture's decoded probes in a scratch file instead of the process's memory. Why (issue [10]):
// a build keeps every probe for the stages that read them after the clustering and the mesh, and
// 1000 probes of 2048x1024 halves are 12.6 GB, more than the machine. Each probe is decoded once,
// written to its slot of an unlinked file, and read back through one read-only shared mapping:
// the pages a stage touches are the kernel's page cache, reclaimable (written to the disk when
// memory runs short), and a stage gives a probe's pages back when it is done with it
// (ProbeImage::release_pages), so the process holds the probes it is working on.
//
// A probe is written in one call, so the page cache holds it in large folios (2 MB on kernel 6.18),
// and a read maps a whole folio: a pass over a probe is six faults, but a lookup in every probe (the
// occluders' silhouette test) maps 2 MB of each. Written 64 KB at a time, the 200-probe 2048x1024
// build peaked at 525 MB instead of 1048 MB but took 25.3 s instead of 21.7 s (docs/benchmarks.md;
// before the silhouette test read probe by probe, which brought whole probes' writes to 744 MB).
//
// The file is created unlinked (O_TMPFILE, or a named file removed at once where the file system
// has no O_TMPFILE): nothing is left behind, whatever ends the process. It should be on a disk,
// not on tmpfs (there the pages are memory that cannot be reclaimed without swap); the caller is
// warned when it is.
#include <cstddef>
#include <filesystem>
#include <memory>

#include "core/probe_image.h"

namespace pf {

class ProbeSpill {
 public:
  // A file of `slots` slots of `slot_bytes` each (rounded up to whole 64 KB blocks) in `dir`.
  // Throws pf::Error naming the directory when it cannot be created or mapped.
  static std::shared_ptr<ProbeSpill> create(const std::filesystem::path& dir, size_t slots, size_t slot_bytes);
  ~ProbeSpill();
  ProbeSpill(const ProbeSpill&) = delete;
  ProbeSpill& operator=(const ProbeSpill&) = delete;

  // Writes `bytes` bytes into slot `slot` (pwrite, so the process maps none of them). Throws
  // pf::Error naming the directory (a full disk, for instance). Slots may be written concurrently.
  void write(size_t slot, const void* data, size_t bytes) const;
  const void* slot_data(size_t slot) const { return base_ + slot * slot_bytes_; }
  // Drops the process's mapping of a slot's pages (they stay in the file and the page cache).
  void release(size_t slot) const;
  void release_all() const;

  const std::filesystem::path& dir() const { return dir_; }
  size_t slot_bytes() const { return slot_bytes_; }
  size_t file_bytes() const { return slot_bytes_ * slots_; }
  bool on_tmpfs() const { return tmpfs_; }

 private:
  ProbeSpill() = default;
  std::filesystem::path dir_;
  int fd_ = -1;
  char* base_ = nullptr;
  size_t slots_ = 0, slot_bytes_ = 0;
  bool tmpfs_ = false;
};

// img written to slot `slot` of spill and read back from there; img itself when there is no spill
// or it does not fit the slot (the capture's size check then names it).
ProbeImage spill_probe(const std::shared_ptr<ProbeSpill>& spill, size_t slot, ProbeImage img);

}  // namespace pf
