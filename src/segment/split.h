#pragma once
// Direct / indirect split of a capture (paper section 4.3): one log-luminance energy histogram over
// every pixel of every probe, smoothed. The paper's threshold is the midpoint (in log luminance) of
// the first crest and the trough after it. Made robust: the first crest is the tallest (the indirect
// mass; dimmer bumps such as shadowed floor are below it), the trough is the deepest minimum between
// it and the next significant crest (not the first dip, which noise creates), and the threshold is
// the log-midpoint of the valley around that trough (see split.cpp for why not the crest midpoint). A capture whose histogram has a single crest holds no direct light (overcast): valid,
// has_direct = false, every mask is zero.
#include <cstdint>
#include <optional>
#include <vector>

#include "capture/capture.h"
#include "core/error.h"
#include "core/pixel_mask.h"

namespace pf {

// Histogram of log10 luminance over all pixels with luminance > 0 (black pixels are counted apart).
struct EnergyHistogram {
  double log_min = 0, log_max = 0;     // log10 luminance range covered by the bins
  std::vector<double> counts;          // pixel counts per bin, as in the paper (not solid-angle weighted)
  std::vector<double> smoothed;        // log(1 + count), Gaussian-smoothed: what the crest/trough search reads
  int64_t zero_pixels = 0;             // pixels with luminance <= 0 (not binned)
  int crest = -1, trough = -1;         // bin indices of the first crest and the trough after it (-1: none)
  int second_crest = -1;               // the crest after the trough (-1: none: no direct light)
  double bin_width() const { return counts.empty() ? 0 : (log_max - log_min) / counts.size(); }
  double bin_centre(int i) const { return log_min + (i + 0.5) * bin_width(); }
};

struct SplitOptions {
  std::optional<double> threshold;  // luminance override (--direct-threshold); skips the histogram search
  int bins = 256;                   // histogram resolution over the data's log-luminance range
  double smoothing_sigma_bins = 3;  // Gaussian smoothing of the histogram, in bins
  // The direct crest must rise out of a real valley (the trough holds at most max_trough_ratio of
  // its count) and its mode must hold at least min_direct_pixels_per_probe x probes pixels (and 4).
  double min_direct_pixels_per_probe = 0.5;
  double max_trough_ratio = 0.5;
  // A "direct: split" bar (core/progress) over the histogram's pass and the masks' pass.
  bool progress = false;
};

struct SplitResult {
  double threshold = 0;                      // luminance; pixels strictly above it are direct
  PixelMasks masks;                          // per probe, a bit a pixel (row-major), true = direct
  EnergyHistogram histogram;                 // log-luminance bins, smoothed, kept for reports
  bool has_direct = false;
  bool threshold_overridden = false;
  int64_t direct_pixels = 0;
};

SplitResult split_direct_indirect(const Capture& capture, const SplitOptions& options = {});

class Progress;
// The histogram alone (used by split_direct_indirect and by reports); progress, when given, advances
// by one per probe.
EnergyHistogram energy_histogram(const Capture& capture, const SplitOptions& options = {},
                                 Progress* progress = nullptr);

}  // namespace pf
