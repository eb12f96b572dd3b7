#pragma once
// An RGB float image in memory. Pixel (c, r): column c from the left, row r from the top.
#include <cstddef>
#include <vector>

#include "core/vec.h"

namespace pf {

struct Image {
  int width = 0, height = 0;
  std::vector<Rgb> pixels;  // row-major

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(static_cast<size_t>(w) * h) {}
  Rgb& at(int c, int r) { return pixels[static_cast<size_t>(r) * width + c]; }
  const Rgb& at(int c, int r) const { return pixels[static_cast<size_t>(r) * width + c]; }
  bool empty() const { return pixels.empty(); }
  size_t size() const { return pixels.size(); }
};

}  // namespace pf
