#include "capture/noise_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Dense>

#include "core/error.h"

namespace pf {

CodeNoise code_noise(const ResponseCurve& curve, const NoiseModel& m) {
  CodeNoise out;
  const int mc = curve.max_code();
  const double k = curve.linear_code_scale();  // X -> linear codes
  const double inv_gain = m.gain > 0 ? 1 / m.gain : 0;
  for (int c = 0; c < 3; ++c) {
    auto& x = out.x[c];
    auto& v = out.var[c];
    x = curve.exposure_table(c);
    v.assign(x.size(), std::numeric_limits<double>::infinity());
    for (int z = 1; z < mc; ++z) {
      const double L = x[z] * k;
      const double slope = 0.5 * (x[z + 1] - x[z - 1]) * k;  // dL/dz
      const double var = L * inv_gain + m.read_noise * m.read_noise + slope * slope * (1.0 / 12 + m.code_noise * m.code_noise) +
                         m.relative * m.relative * L * L;
      v[z] = var / (k * k);
    }
  }
  return out;
}

namespace {

constexpr int kParams = 4;  // 1/gain, read_noise^2, relative^2, code_noise^2

struct Row {
  double level;                 // signal level (sort key)
  std::array<double, kParams> f;  // features
  double d2, q;                 // d^2, quantisation variance
};

using Vec = Eigen::Matrix<double, kParams, 1>;

// Non-negative least squares over the parameters by enumerating the active sets (at most 15 solves).
// fixed[i] >= 0 pins parameter i. Rows are relative (each divided by its target).
Vec nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& y, const std::array<double, kParams>& fixed) {
  Vec best = Vec::Zero();
  double best_res = std::numeric_limits<double>::infinity();
  for (int mask = 0; mask < (1 << kParams); ++mask) {
    Eigen::VectorXd rhs = y;
    std::vector<int> free;
    Vec p = Vec::Zero();
    for (int i = 0; i < kParams; ++i) {
      if (fixed[i] >= 0) {
        p[i] = fixed[i];
        rhs -= A.col(i) * fixed[i];
      } else if (mask & (1 << i)) {
        free.push_back(i);
      }
    }
    if (!free.empty()) {
      Eigen::MatrixXd Af(A.rows(), static_cast<Eigen::Index>(free.size()));
      for (size_t f = 0; f < free.size(); ++f) Af.col(static_cast<Eigen::Index>(f)) = A.col(free[f]);
      Eigen::VectorXd sol = Af.colPivHouseholderQr().solve(rhs);
      bool ok = true;
      for (size_t f = 0; f < free.size(); ++f) ok &= sol[static_cast<Eigen::Index>(f)] >= 0, p[free[f]] = sol[static_cast<Eigen::Index>(f)];
      if (!ok) continue;
    }
    const double res = (A * p - y).squaredNorm();
    if (res < best_res) best_res = res, best = p;
  }
  return best;
}

std::vector<Row> pair_rows(std::span<const BracketImages> sets, const ResponseCurve& curve, const CodeNoise& q0,
                           size_t max_values) {
  const int mc = curve.max_code();
  const double k = curve.linear_code_scale();
  const int lo = std::max(2, mc / 50), hi = mc - std::max(2, mc / 33);
  std::vector<Row> rows;
  // At most ~max_values pixel values in all: runs of 16 consecutive pixels (48 values, read as a
  // stream: a stride over single values cost a cache miss each, 25 ms for 20 000 values of eight
  // 1024x512 exposures) `stride` runs apart. Plenty for 24 bins, and the fit runs after every
  // Robertson round.
  constexpr size_t kRun = 48;
  size_t total = 0;
  for (const auto& s : sets) total += static_cast<size_t>(s.width) * s.height * 3;
  const size_t stride = std::max<size_t>(1, total / std::max<size_t>(1, max_values));
  for (const auto& s : sets) {
    std::vector<size_t> order(s.exposures.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.exposures[a] < s.exposures[b]; });
    const size_t n = static_cast<size_t>(s.width) * s.height * 3;
    for (size_t o = 0; o + 1 < order.size(); ++o) {
      const size_t j = order[o], jk = order[o + 1];
      const double rho = s.exposures[jk] / s.exposures[j];
      if (!(rho > 1.05)) continue;
      for (size_t v0 = 0; v0 < n; v0 += stride * kRun) {
        const size_t v1 = std::min(n, v0 + kRun);
        for (size_t v = v0; v < v1; ++v) {
          const int zj = s.codes[j][v], zk = s.codes[jk][v];
          if (zj < lo || zj > hi || zk < lo || zk > hi) continue;
          const int c = static_cast<int>(v % 3);
          const double Lj = q0.x[c][zj] * k, Lk = q0.x[c][zk] * k;
          const double d = Lk - rho * Lj;
          // q0 was built with a zero model: its variance is the quantisation term alone.
          const double q = (q0.var[c][zk] + rho * rho * q0.var[c][zj]) * k * k;
          // The quantisation variance is slope^2 / 12: 12 q is the code-noise feature.
          rows.push_back({Lk + rho * rho * Lj, {Lk + rho * rho * Lj, 1 + rho * rho, Lk * Lk + rho * rho * Lj * Lj, 12 * q}, d * d, q});
        }
      }
    }
  }
  return rows;
}

}  // namespace

NoiseModel estimate_noise(std::span<const BracketImages> sets, const ResponseCurve& curve, const NoiseOverrides& o,
                          bool* fitted) {
  NoiseModel m;
  const CodeNoise q0 = code_noise(curve, NoiseModel{});
  std::vector<Row> rows = pair_rows(sets, curve, q0, o.max_values);
  if (fitted) *fitted = false;
  const std::array<double, kParams> fixed = {o.gain > 0 ? 1 / o.gain : -1,
                                             o.read_noise >= 0 ? o.read_noise * o.read_noise : -1, -1, -1};
  Vec p = Vec::Zero();
  p[0] = fixed[0] >= 0 ? fixed[0] : 0, p[1] = fixed[1] >= 0 ? fixed[1] : 0;
  const int nbins = 24;
  if (rows.size() >= static_cast<size_t>(nbins) * 20) {
    // Equal-count bins over the signal: the bins' boundaries by nth_element, each bin's rows gathered
    // unsorted (a full sort of the rows cost 11 ms of 15 for one 1024x512 probe).
    {
      std::vector<std::pair<double, uint32_t>> key(rows.size());
      for (size_t r = 0; r < rows.size(); ++r) key[r] = {rows[r].level, static_cast<uint32_t>(r)};
      for (int bin = 1; bin < nbins; ++bin) {
        const size_t lo = rows.size() * (bin - 1) / nbins, at = rows.size() * bin / nbins;
        std::nth_element(key.begin() + static_cast<std::ptrdiff_t>(lo), key.begin() + static_cast<std::ptrdiff_t>(at), key.end());
      }
      std::vector<Row> binned(rows.size());
      for (size_t r = 0; r < rows.size(); ++r) binned[r] = rows[key[r].second];
      rows = std::move(binned);
    }
    Eigen::MatrixXd A(nbins, kParams);
    Eigen::VectorXd y(nbins);
    for (int bin = 0; bin < nbins; ++bin) {
      const size_t r0 = rows.size() * bin / nbins, r1 = rows.size() * (bin + 1) / nbins;
      std::vector<double> d2;
      std::array<double, kParams> f{};
      double q = 0;
      for (size_t r = r0; r < r1; ++r) {
        d2.push_back(rows[r].d2), q += rows[r].q;
        for (int i = 0; i < kParams; ++i) f[i] += rows[r].f[i];
      }
      const double cnt = static_cast<double>(r1 - r0);
      std::nth_element(d2.begin(), d2.begin() + d2.size() / 2, d2.end());
      // Median of a chi-square with one degree of freedom: 0.4549 sigma^2.
      const double var = d2[d2.size() / 2] / 0.4549 - q / cnt;
      const double target = std::max(var, 0.25 * q / cnt + 1e-12);
      for (int i = 0; i < kParams; ++i) A(bin, i) = f[i] / cnt / target;
      y[bin] = std::max(var, 0.0) / target;
    }
    p = nnls(A, y, fixed);
    if (fitted) *fitted = true;
  }
  m.gain = p[0] > 0 ? 1 / p[0] : 1e9;  // no shot noise measurable: a very large gain
  m.read_noise = std::sqrt(p[1]);
  m.relative = std::sqrt(p[2]);
  m.code_noise = std::sqrt(p[3]);
  const bool given = o.gain > 0 || o.read_noise >= 0;
  const bool all_given = o.gain > 0 && o.read_noise >= 0;
  m.source = all_given ? "given" : given ? "estimated+given" : "estimated";
  return m;
}

NoiseModel probe_noise(const BracketImages& set, const ResponseCurve& curve, const NoiseOverrides& overrides) {
  NoiseOverrides o = overrides;
  o.max_values = 20000;
  bool fitted = false;
  const NoiseModel m = estimate_noise(std::span<const BracketImages>(&set, 1), curve, o, &fitted);
  return fitted || curve.noise.empty() ? m : curve.noise;
}

}  // namespace pf
