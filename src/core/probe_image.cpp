#include "core/probe_image.h"

#include "core/error.h"
#include "core/probe_spill.h"

namespace pf {

ProbeImage ProbeImage::from_half(int width, int height, HalfPixels rgb) {
  if (width < 0 || height < 0 || rgb.size() != static_cast<size_t>(width) * height * 3)
    throw Error("ProbeImage::from_half: " + std::to_string(rgb.size()) + " halves for " +
                std::to_string(width) + "x" + std::to_string(height) + " RGB pixels");
  ProbeImage out;
  out.width = width;
  out.height = height;
  out.half_ = std::move(rgb);
  out.point_at_own();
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
  out.point_at_own();
  return out;
}

ProbeImage ProbeImage::spilled(std::shared_ptr<const ProbeSpill> spill, size_t slot, int width, int height, bool half) {
  ProbeImage out;
  out.width = width;
  out.height = height;
  const void* p = spill->slot_data(slot);
  if (half) out.h_ = static_cast<const uint16_t*>(p);
  else out.f_ = static_cast<const Rgb*>(p);
  out.spill_ = std::move(spill);
  out.slot_ = slot;
  return out;
}

ProbeImage& ProbeImage::operator=(ProbeImage&& o) noexcept {
  if (this == &o) return *this;
  width = o.width, height = o.height;
  float_ = std::move(o.float_), half_ = std::move(o.half_);
  spill_ = std::move(o.spill_), slot_ = o.slot_;
  adopt_pointers(o);
  o.reset();
  return *this;
}

void ProbeImage::release_pages() const {
  if (spill_) spill_->release(slot_);
}

Image ProbeImage::to_image() const {
  Image out(width, height);
  for (size_t k = 0; k < size(); ++k) out.pixels[k] = (*this)[k];
  return out;
}

}  // namespace pf
