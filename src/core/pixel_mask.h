#pragma once
// A probe's direct pixels, one bit a pixel (row-major, true = direct), for the stages after the
// direct part (the indirect part's features, sweep and texture, the fill). Why bits: the masks live
// beside the pixels through the whole indirect build, and at a byte a pixel they were 170 MB of an
// 81-probe 2048x1024 build's 1.5 GB (std::vector<bool> is the standard packed bit vector).
#include <cstdint>
#include <vector>

namespace pf {

using PixelMask = std::vector<bool>;
using PixelMasks = std::vector<PixelMask>;  // per probe; an empty mask: no direct pixels

inline PixelMask to_pixel_mask(const std::vector<uint8_t>& bytes) {
  PixelMask m(bytes.size());
  for (size_t k = 0; k < bytes.size(); ++k) m[k] = bytes[k] != 0;
  return m;
}

inline std::vector<uint8_t> to_byte_mask(const PixelMask& bits) {
  std::vector<uint8_t> m(bits.size());
  for (size_t k = 0; k < bits.size(); ++k) m[k] = bits[k] ? 1 : 0;
  return m;
}

inline PixelMasks to_pixel_masks(const std::vector<std::vector<uint8_t>>& bytes) {
  PixelMasks out;
  out.reserve(bytes.size());
  for (const auto& b : bytes) out.push_back(to_pixel_mask(b));
  return out;
}

}  // namespace pf
