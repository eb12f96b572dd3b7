#pragma once
// A probe's pixels, held in the precision its file stores them: half-float RGB (6 bytes a pixel) when
// the file's channels are half, float RGB (12) otherwise. Why: the pixels are most of a build's
// memory (196 probes at 2048x1024: 4.9 GB as floats, 2.5 GB as halves), and every half is exact as a
// float, so each stage reads the very numbers a float copy would give it.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Imath/half.h>

#include "core/huge_pages.h"
#include "core/image.h"

namespace pf {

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
  ProbeImage(const Image& img) : width(img.width), height(img.height), float_(img.pixels.begin(), img.pixels.end()) {}
  static ProbeImage from_half(int width, int height, HalfPixels rgb);
  static ProbeImage from_float(int width, int height, FloatPixels rgb);

  // Values, not references (a half has no float to refer to); const, so that writing through one
  // (image.at(c, r) = v) does not compile instead of changing a temporary.
  const Rgb operator[](size_t k) const {
    if (half_.empty()) return float_[k];
    const uint16_t* h = &half_[3 * k];
    return {imath_half_to_float(h[0]), imath_half_to_float(h[1]), imath_half_to_float(h[2])};
  }
  const Rgb at(int c, int r) const { return (*this)[static_cast<size_t>(r) * width + c]; }
  size_t size() const { return static_cast<size_t>(width) * height; }
  bool empty() const { return size() == 0; }
  bool is_half() const { return !half_.empty(); }
  size_t bytes() const { return float_.size() * sizeof(Rgb) + half_.size() * sizeof(uint16_t); }
  Image to_image() const;  // a float copy

 private:
  FloatPixels float_;
  HalfPixels half_;
};

}  // namespace pf
