#pragma once
// The error of merged HDR probes against their truth, as issue 13 defines it: over every pixel whose
// true luminance some exposure records well (0.02 / t_max .. 0.9 / t_min, in exposure units: X = 1
// saturates), the three RGB values of the merge times one global scale s against the true values,
// relative error |s m - t| / t per value, s = the median of t / m over all those values of all probes
// (a merge knows radiance only up to one scale; a per-channel scale error counts).
#include <cstddef>
#include <span>

#include "core/image.h"

namespace pf {

struct HdrError {
  double scale = 0;        // s
  double median = 0, p90 = 0;
  size_t values = 0;       // RGB values scored
  size_t non_finite = 0;   // merged values that are NaN or Inf (over the whole images)
};

// `truth` in exposure units per second (radiance times the camera's gain), one per merged image.
HdrError hdr_error(std::span<const Image> merged, std::span<const Image> truth, double t_min, double t_max);

}  // namespace pf
