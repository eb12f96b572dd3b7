#pragma once
// The error of merged HDR probes against their truth, as issue 13 defines it: over every pixel whose
// true luminance some exposure records well (0.02 / t_max .. 0.9 / t_min, in exposure units: X = 1
// saturates), the three RGB values of the merge times one global scale s against the true values,
// relative error |s m - t| / t per value, s = the median of t / m over all those values of all probes
// (a merge knows radiance only up to one scale; a per-channel scale error counts).
#include <cstddef>
#include <span>
#include <vector>

#include "core/image.h"

namespace pf {

struct HdrError {
  double scale = 0;        // s
  double median = 0, p90 = 0;
  size_t values = 0;       // RGB values scored
  size_t non_finite = 0;   // merged values that are NaN or Inf (over the whole images)
};

// Relative errors of several captures pooled (each capture scored with its own scale s): a
// histogram over log10 of the error, 2000 bins per decade from 1e-7 to 1e3 (quantiles to 0.12%).
class ErrorPool {
 public:
  void add(double err);
  void merge(const ErrorPool& other);
  double quantile(double q) const;
  size_t count() const { return total_; }

 private:
  static constexpr int kPerDecade = 2000, kDecades = 10;
  std::vector<size_t> bins_ = std::vector<size_t>(kPerDecade * kDecades + 2, 0);
  size_t total_ = 0;
};

// `truth` in exposure units per second (radiance times the camera's gain), one per merged image.
// `pool`, if given, receives every scored value's error.
HdrError hdr_error(std::span<const Image> merged, std::span<const Image> truth, double t_min, double t_max,
                   ErrorPool* pool = nullptr);

}  // namespace pf
