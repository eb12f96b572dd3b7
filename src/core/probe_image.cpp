#include "core/probe_image.h"

#include "core/error.h"

namespace pf {

ProbeImage ProbeImage::from_half(int width, int height, HalfPixels rgb) {
  if (width < 0 || height < 0 || rgb.size() != static_cast<size_t>(width) * height * 3)
    throw Error("ProbeImage::from_half: " + std::to_string(rgb.size()) + " halves for " +
                std::to_string(width) + "x" + std::to_string(height) + " RGB pixels");
  ProbeImage out;
  out.width = width;
  out.height = height;
  out.half_ = std::move(rgb);
  return out;
}

ProbeImage ProbeImage::from_float(int width, int height, FloatPixels rgb) {
  if (width < 0 || height < 0 || rgb.size() != static_cast<size_t>(width) * height)
    throw Error("ProbeImage::from_float: " + std::to_string(rgb.size()) + " pixels for " + std::to_string(width) +
                "x" + std::to_string(height));
  ProbeImage out;
  out.width = width;
  out.height = height;
  out.float_ = std::move(rgb);
  return out;
}

Image ProbeImage::to_image() const {
  Image out(width, height);
  for (size_t k = 0; k < size(); ++k) out.pixels[k] = (*this)[k];
  return out;
}

}  // namespace pf
