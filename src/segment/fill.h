#pragma once
// The indirect part of a probe: its direct pixels replaced by a fill from their surroundings (OpenCV
// Telea inpainting per channel), so that L = L_direct + L_indirect counts no light twice.
#include <cstdint>
#include <vector>

#include "capture/capture.h"
#include "core/pixel_mask.h"

namespace pf {

Image fill_direct_pixels(Image image, const PixelMask& mask);
Image fill_direct_pixels(const ProbeImage& image, const PixelMask& mask);
// A copy of the capture whose images are the filled indirect parts (masks: per probe, 1 = direct);
// progress: an "indirect fill" bar (core/progress) over the probes.
Capture indirect_capture(const Capture& capture, const PixelMasks& masks,
                         bool progress = false);

}  // namespace pf
