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

HdrError hdr_error(std::span<const Image> merged, std::span<const Image> truth, double t_min, double t_max) {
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
  }
  e.median = quantile(err, 0.5);
  e.p90 = quantile(err, 0.9);
  return e;
}

}  // namespace pf
