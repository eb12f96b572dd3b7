#include "segment/split.h"

#include <spdlog/spdlog.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/progress.h"

namespace pf {

EnergyHistogram energy_histogram(const Capture& cap, const SplitOptions& opt, Progress* progress) {
  EnergyHistogram h;
  const int bins = std::max(16, opt.bins);
  // Range: log10 of the smallest and largest positive luminance. The dimmest 0.01% of pixels are
  // clamped into the first bin so that a few near-zero noise pixels do not stretch the axis. One
  // parallel pass (log10 once per pixel) fills a fine histogram over log10 in [-16, 16] (2^16 bins,
  // 0.0005 decades) with integer counts, so the result does not depend on the thread count; the
  // quantile and the real bins are read from it (each fine bin goes to the bin holding its centre).
  const size_t np = cap.probes.size();
  constexpr int kFine = 1 << 16;
  constexpr double kLo = -16, kHi = 16;
  struct Acc {
    std::vector<int64_t> fine = std::vector<int64_t>(kFine, 0);
    int64_t zero = 0;
    float lmax = -INFINITY;
  };
  tbb::enumerable_thread_specific<Acc> accs;
  tbb::parallel_for(size_t(0), np, [&](size_t i) {
    Acc& a = accs.local();
    const double inv = kFine / (kHi - kLo);
    const ProbeImage& img = cap.probes[i].image;
    for (size_t k = 0; k < img.size(); ++k) {
      float y = luminance(img[k]);
      if (!(y > 0)) {
        ++a.zero;
        continue;
      }
      float l = std::log10(y);
      a.lmax = std::max(a.lmax, l);
      ++a.fine[std::clamp(static_cast<int>((l - kLo) * inv), 0, kFine - 1)];
    }
    img.release_pages();
    if (progress) progress->advance();
  });
  std::vector<int64_t> fine(kFine, 0);
  float gmax = -INFINITY;
  int64_t positive = 0;
  for (const auto& a : accs) {
    h.zero_pixels += a.zero;
    gmax = std::max(gmax, a.lmax);
    for (int k = 0; k < kFine; ++k) fine[k] += a.fine[k];
  }
  for (auto c : fine) positive += c;
  h.counts.assign(bins, 0.0);
  h.smoothed.assign(bins, 0.0);
  if (positive == 0) return h;
  const double fw = (kHi - kLo) / kFine;
  int64_t k = positive / 10000, acc = 0;
  int q = 0;
  for (; q < kFine; ++q) {
    acc += fine[q];
    if (acc > k) break;
  }
  double lo = kLo + q * fw;
  double hi = std::max<double>(gmax, lo + fw);
  if (hi - lo < 1e-6) hi = lo + 1e-6;
  // A little head room so the brightest pixel sits inside the last bin.
  double span = hi - lo;
  h.log_min = lo;
  h.log_max = hi + span * 1e-6;
  const double inv = bins / (h.log_max - h.log_min);
  for (int f = 0; f < kFine; ++f) {
    if (!fine[f]) continue;
    double centre = kLo + (f + 0.5) * fw;
    h.counts[std::clamp(static_cast<int>((centre - h.log_min) * inv), 0, bins - 1)] += static_cast<double>(fine[f]);
  }
  // Smooth log(1 + count): the direct crest holds orders of magnitude fewer pixels than the
  // indirect one, so crests and troughs are compared on a log scale.
  double sigma = std::max(0.5, opt.smoothing_sigma_bins);
  int rad = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> lc(bins);
  for (int i = 0; i < bins; ++i) lc[i] = std::log1p(h.counts[i]);
  for (int i = 0; i < bins; ++i) {
    double s = 0, ws = 0;
    for (int d = -rad; d <= rad; ++d) {
      int j = i + d;
      if (j < 0 || j >= bins) continue;
      double w = std::exp(-0.5 * d * d / (sigma * sigma));
      s += w * lc[j];
      ws += w;
    }
    h.smoothed[i] = s / ws;
  }
  // First crest: the tallest one (the indirect light holds most pixels). Lower bumps (a dark floor
  // in shadow) sit below it in luminance and are not "direct" whatever their shape.
  const auto& s = h.smoothed;
  int crest = static_cast<int>(std::max_element(s.begin(), s.end()) - s.begin());
  h.crest = crest;
  // Second crest: the first local maximum above the first crest that rises out of a real valley:
  // the deepest point between them holds at most max_trough_ratio of its count, and the mode above
  // that trough holds at least min_direct_pixels_per_probe x probes pixels (a handful of hot pixels
  // is not a light; a light one pixel wide seen by half the probes is).
  int best_trough = -1, best_crest = -1;
  int trough = crest;
  for (int j = crest + 1; j < bins; ++j) {
    if (s[j] < s[trough]) trough = j;
    bool local_max = (j == bins - 1 || s[j] >= s[j + 1]) && s[j] > s[j - 1];
    if (!local_max || trough == crest) continue;
    double ratio = std::expm1(s[trough]) / std::max(1e-12, std::expm1(s[j]));
    if (ratio > opt.max_trough_ratio) continue;
    // Pixels above the trough.
    double above = 0;
    for (int i = trough + 1; i < bins; ++i) above += h.counts[i];
    if (above < std::max(4.0, opt.min_direct_pixels_per_probe * static_cast<double>(cap.probes.size()))) continue;
    // The deepest minimum between the first crest and this crest (ties: the middle of the flat run).
    int lo_t = trough, hi_t = trough;
    while (hi_t + 1 < j && s[hi_t + 1] <= s[trough] + 1e-12) ++hi_t;
    best_trough = (lo_t + hi_t) / 2;
    best_crest = j;
    break;
  }
  h.trough = best_trough;
  h.second_crest = best_crest;
  return h;
}

SplitResult split_direct_indirect(const Capture& cap, const SplitOptions& opt) {
  SplitResult r;
  Progress bar("direct: split", 2 * static_cast<int64_t>(cap.probes.size()), opt.progress);
  r.histogram = energy_histogram(cap, opt, &bar);
  const auto& h = r.histogram;
  if (opt.threshold) {
    if (!(*opt.threshold > 0) || !std::isfinite(*opt.threshold))
      throw Error("--direct-threshold must be a positive luminance");
    r.threshold = *opt.threshold;
    r.threshold_overridden = true;
  } else if (h.trough >= 0) {
    // The threshold is the midpoint, in log luminance, of the valley around the trough: the run of
    // bins between the two crests whose smoothed log-count lies within 10% of the crest-to-trough
    // depth above the trough. Deviation from the paper (midpoint of the first crest and the trough):
    // that point falls inside the indirect crest's bright tail whenever the valley is wide (on
    // two_lights it doubles the direct pixel count with lit floor pixels); the valley's midpoint is
    // as far as possible from both modes.
    const auto& sm = h.smoothed;
    double level = sm[h.trough] + 0.1 * (sm[h.crest] - sm[h.trough]);
    int a = h.trough, b = h.trough;
    while (a - 1 > h.crest && sm[a - 1] <= level) --a;
    while (b + 1 < h.second_crest && sm[b + 1] <= level) ++b;
    r.threshold = std::pow(10.0, 0.5 * (h.bin_centre(a) + h.bin_centre(b)));
  } else {
    r.threshold = std::numeric_limits<double>::infinity();
  }
  r.masks.resize(cap.probes.size());
  std::vector<int64_t> counts(cap.probes.size(), 0);
  float thr = std::isfinite(r.threshold) ? static_cast<float>(r.threshold) : std::numeric_limits<float>::infinity();
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    const ProbeImage& px = cap.probes[i].image;
    auto& m = r.masks[i];
    m.assign(px.size(), false);
    for (size_t k = 0; k < px.size(); ++k)
      if (luminance(px[k]) > thr && cap.map.pixel_valid(static_cast<int>(k % cap.width()), static_cast<int>(k / cap.width()))) {
        m[k] = true;
        ++counts[i];
      }
    px.release_pages();
    bar.advance();
  });
  bar.done();
  for (auto c : counts) r.direct_pixels += c;
  r.has_direct = r.direct_pixels > 0;
  return r;
}

}  // namespace pf
