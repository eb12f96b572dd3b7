#include "core/probe_spill.h"

#include <fcntl.h>
#include <linux/magic.h>
#include <sys/mman.h>
#include <sys/statfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"

namespace pf {
namespace fs = std::filesystem;

namespace {

constexpr size_t kSpillGrain = size_t(64) << 10;

std::string why() { return std::strerror(errno); }

// An unlinked file in dir: O_TMPFILE where the file system has it, else a named one removed at once.
int unlinked_file(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
  std::string name = (dir / ".probefield-spill-XXXXXX").string();
  fd = ::mkostemp(name.data(), O_CLOEXEC);
  if (fd < 0) throw Error("probe spill: cannot create a scratch file in " + dir.string() + ": " + why());
  ::unlink(name.c_str());
  return fd;
}

}  // namespace

std::shared_ptr<ProbeSpill> ProbeSpill::create(const fs::path& dir_in, size_t slots, size_t slot_bytes) {
  const fs::path dir = dir_in.empty() ? fs::path(".") : dir_in;
  std::shared_ptr<ProbeSpill> s(new ProbeSpill());
  s->dir_ = dir;
  s->slots_ = slots;
  s->slot_bytes_ = (slot_bytes + kSpillGrain - 1) / kSpillGrain * kSpillGrain;
  s->fd_ = unlinked_file(dir);
  struct statfs st{};
  s->tmpfs_ = ::fstatfs(s->fd_, &st) == 0 && st.f_type == TMPFS_MAGIC;
  const size_t total = s->file_bytes();
  if (total == 0) return s;
  // A sparse file of the full size: slots are written in any order, and a half probe leaves the
  // second half of its (float-sized) slot unallocated.
  if (::ftruncate(s->fd_, static_cast<off_t>(total)) != 0)
    throw Error("probe spill: cannot size a " + std::to_string(total >> 20) + " MB scratch file in " + dir.string() +
                ": " + why());
  void* p = ::mmap(nullptr, total, PROT_READ, MAP_SHARED, s->fd_, 0);
  if (p == MAP_FAILED) throw Error("probe spill: cannot map the scratch file in " + dir.string() + ": " + why());
  s->base_ = static_cast<char*>(p);
  return s;
}

ProbeSpill::~ProbeSpill() {
  if (base_) ::munmap(base_, file_bytes());
  if (fd_ >= 0) ::close(fd_);
}

void ProbeSpill::write(size_t slot, const void* data, size_t bytes) const {
  if (slot >= slots_ || bytes > slot_bytes_)
    throw Error("probe spill: " + std::to_string(bytes) + " bytes do not fit slot " + std::to_string(slot));
  const char* src = static_cast<const char*>(data);
  off_t at = static_cast<off_t>(slot * slot_bytes_);
  while (bytes > 0) {
    const ssize_t n = ::pwrite(fd_, src, bytes, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error("probe spill: writing the scratch file in " + dir_.string() + " failed: " + why());
    src += n, at += n, bytes -= static_cast<size_t>(n);
  }
}

void ProbeSpill::release(size_t slot) const {
  if (base_ && slot < slots_) ::madvise(base_ + slot * slot_bytes_, slot_bytes_, MADV_DONTNEED);
}

void ProbeSpill::release_all() const {
  if (base_) ::madvise(base_, file_bytes(), MADV_DONTNEED);
}

ProbeImage spill_probe(const std::shared_ptr<ProbeSpill>& spill, size_t slot, ProbeImage img) {
  if (!spill || img.empty() || img.bytes() > spill->slot_bytes()) return img;
  spill->write(slot, img.data(), img.bytes());
  return ProbeImage::spilled(spill, slot, img.width, img.height, img.is_half());
}

}  // namespace pf
