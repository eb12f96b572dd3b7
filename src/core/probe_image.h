#pragma once
// A probe's pixels, held in the precision its file stores them: half-float RGB (6 bytes a pixel) when
// the file's channels are half, float RGB (12) otherwise. Why: the pixels are most of a build's
// memory (196 probes at 2048x1024: 4.9 GB as floats, 2.5 GB as halves), and every half is exact as a
// float, so each stage reads the very numbers a float copy would give it.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Imath/half.h>

#include "core/huge_pages.h"
#include "core/image.h"

namespace pf {

class ProbeSpill;

// 3 half-float bit patterns a pixel, row-major, in memory the kernel may back with huge pages.
using HalfPixels = std::vector<uint16_t, HugePageAllocator<uint16_t>>;
// Float RGB pixels in the same kind of memory.
using FloatPixels = std::vector<Rgb, HugePageAllocator<Rgb>>;

class ProbeImage {
 public:
  int width = 0, height = 0;

  ProbeImage() = default;
  // Implicit on purpose: synthetic captures, merges and fills hand their float images over as they
  // are (copied into probe memory; decoded files go straight there through from_float).
  ProbeImage(const Image& img) : width(img.width), height(img.height), float_(img.pixels.begin(), img.pixels.end()) {
    point_at_own();
  }
  ProbeImage(const ProbeImage& o)
      : width(o.width), height(o.height), float_(o.float_), half_(o.half_), spill_(o.spill_), slot_(o.slot_) {
    adopt_pointers(o);
  }
  ProbeImage(ProbeImage&& o) noexcept
      : width(o.width), height(o.height), float_(std::move(o.float_)), half_(std::move(o.half_)),
        spill_(std::move(o.spill_)), slot_(o.slot_) {
    adopt_pointers(o);
    o.reset();
  }
  ProbeImage& operator=(const ProbeImage& o) {
    if (this != &o) *this = ProbeImage(o);
    return *this;
  }
  ProbeImage& operator=(ProbeImage&& o) noexcept;
  static ProbeImage from_half(int width, int height, HalfPixels rgb);
  static ProbeImage from_float(int width, int height, FloatPixels rgb);
  // Pixels that live in slot `slot` of a spill file (core/probe_spill.h): the image reads them
  // through the spill's mapping and keeps the spill open.
  static ProbeImage spilled(std::shared_ptr<const ProbeSpill> spill, size_t slot, int width, int height, bool half);

  // Values, not references (a half has no float to refer to); const, so that writing through one
  // (image.at(c, r) = v) does not compile instead of changing a temporary.
  const Rgb operator[](size_t k) const {
    if (!h_) return f_[k];
    const uint16_t* h = h_ + 3 * k;
    return {imath_half_to_float(h[0]), imath_half_to_float(h[1]), imath_half_to_float(h[2])};
  }
  const Rgb at(int c, int r) const { return (*this)[static_cast<size_t>(r) * width + c]; }
  size_t size() const { return static_cast<size_t>(width) * height; }
  bool empty() const { return size() == 0; }
  bool is_half() const { return h_ != nullptr; }
  bool is_spilled() const { return spill_ != nullptr; }
  size_t bytes() const { return size() * (h_ ? 3 * sizeof(uint16_t) : sizeof(Rgb)); }
  Image to_image() const;  // a float copy
  const void* data() const { return h_ ? static_cast<const void*>(h_) : static_cast<const void*>(f_); }
  // A spilled image gives its pages back to the spill's file (they are read again from the page
  // cache, or the disk, when next touched); a stage calls this when it is done with a probe, so
  // the process holds the probes it works on, not every probe it has read. Nothing for pixels in
  // memory.
  void release_pages() const;
  // The spill an image reads from (null for pixels in memory).
  const ProbeSpill* spill() const { return spill_.get(); }

 private:
  void point_at_own() {
    f_ = float_.empty() ? nullptr : float_.data();
    h_ = half_.empty() ? nullptr : half_.data();
  }
  // A spilled image shares the other's view of the mapping; an owned one points at its own copy.
  void adopt_pointers(const ProbeImage& o) {
    if (spill_) f_ = o.f_, h_ = o.h_;
    else point_at_own();
  }
  void reset() noexcept {
    width = height = 0;
    float_.clear(), half_.clear(), spill_.reset();
    f_ = nullptr, h_ = nullptr, slot_ = 0;
  }
  FloatPixels float_;
  HalfPixels half_;
  // The pixels: float_ or half_ above, or a spill's slot.
  const Rgb* f_ = nullptr;
  const uint16_t* h_ = nullptr;
  std::shared_ptr<const ProbeSpill> spill_;
  size_t slot_ = 0;
};

}  // namespace pf
