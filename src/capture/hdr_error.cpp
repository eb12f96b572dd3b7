#include "capture/hdr_error.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace pf {

namespace {

double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

void ErrorPool::add(double err) {
  size_t b;
  if (!(err > 1e-7)) b = 0;                                   // exact (or NaN-free tiny) values
  else if (!(err < 1e3)) b = bins_.size() - 1;                // huge or not finite
  else b = 1 + std::min<size_t>(kPerDecade * kDecades - 1, static_cast<size_t>((std::log10(err) + 7) * kPerDecade));
  ++bins_[b];
  ++total_;
}

void ErrorPool::merge(const ErrorPool& o) {
  for (size_t b = 0; b < bins_.size(); ++b) bins_[b] += o.bins_[b];
  total_ += o.total_;
}

double ErrorPool::quantile(double q) const {
  if (total_ == 0) return 0;
  const size_t k = std::min(total_ - 1, static_cast<size_t>(q * static_cast<double>(total_)));
  size_t seen = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen > k) {
      if (b == 0) return 0;
      if (b + 1 == bins_.size()) return 1e3;
      return std::pow(10.0, (static_cast<double>(b) - 0.5) / kPerDecade - 7);  // the bin's middle
    }
  }
  return 1e3;
}

HdrError hdr_error(std::span<const Image> merged, std::span<const Image> truth, double t_min, double t_max,
                   ErrorPool* pool) {
  if (merged.size() != truth.size()) throw Error("hdr_error: merged and truth counts differ");
  const double lo = 0.02 / t_max, hi = 0.9 / t_min;
  std::vector<double> m, t;
  HdrError e;
  for (size_t k = 0; k < merged.size(); ++k) {
    if (merged[k].size() != truth[k].size()) throw Error("hdr_error: merged and truth sizes differ");
    for (size_t i = 0; i < truth[k].size(); ++i) {
      const Rgb& a = merged[k].pixels[i];
      for (int c = 0; c < 3; ++c) e.non_finite += !std::isfinite(a[c]);
      const Rgb& b = truth[k].pixels[i];
      const double y = luminance(b);
      if (!(y >= lo && y <= hi)) continue;
      for (int c = 0; c < 3; ++c)
        if (b[c] > 0) m.push_back(a[c]), t.push_back(b[c]);
    }
  }
  e.values = m.size();
  if (m.empty()) return e;
  std::vector<double> ratio(m.size());
  for (size_t i = 0; i < m.size(); ++i) ratio[i] = m[i] > 0 ? t[i] / m[i] : 0;
  e.scale = quantile(ratio, 0.5);
  std::vector<double> err(m.size());
  for (size_t i = 0; i < m.size(); ++i) {
    const double d = std::abs(e.scale * m[i] - t[i]) / t[i];
    err[i] = std::isfinite(d) ? d : 1e30;
    if (pool) pool->add(err[i]);
  }
  e.median = quantile(err, 0.5);
  e.p90 = quantile(err, 0.9);
  return e;
}

}  // namespace pf
