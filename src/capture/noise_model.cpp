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
    x.resize(static_cast<size_t>(mc) + 1);
    v.assign(x.size(), std::numeric_limits<double>::infinity());
    for (int z = 0; z <= mc; ++z) x[z] = std::exp(curve.log_exposure(c, z));
    for (int z = 1; z < mc; ++z) {
      const double L = x[z] * k;
      const double slope = 0.5 * (x[z + 1] - x[z - 1]) * k;  // dL/dz
      const double var = L * inv_gain + m.read_noise * m.read_noise + slope * slope / 12 +
                         m.relative * m.relative * L * L;
      v[z] = var / (k * k);
    }
  }
  return out;
}

namespace {

struct Row {
  double level, a, b, c, d2, q;  // signal level (sort key), features, d^2, quantisation variance
};

// Non-negative least squares over 3 parameters by enumerating the active sets (at most 7 solves).
// fixed[i] >= 0 pins parameter i. Rows are relative (each divided by its target).
Eigen::Vector3d nnls3(const Eigen::MatrixXd& A, const Eigen::VectorXd& y, const std::array<double, 3>& fixed) {
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_res = std::numeric_limits<double>::infinity();
  for (int mask = 0; mask < 8; ++mask) {
    Eigen::VectorXd rhs = y;
    std::vector<int> free;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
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

std::vector<Row> pair_rows(std::span<const BracketImages> sets, const ResponseCurve& curve, const CodeNoise& q0) {
  const int mc = curve.max_code();
  const double k = curve.linear_code_scale();
  const int lo = std::max(2, mc / 50), hi = mc - std::max(2, mc / 33);
  std::vector<Row> rows;
  // At most ~400 000 pixel values in all (a stride over each set): plenty for 24 bins, and the fit runs
  // after every Robertson round.
  size_t total = 0;
  for (const auto& s : sets) total += static_cast<size_t>(s.width) * s.height * 3;
  const size_t stride = std::max<size_t>(1, total / 400000);
  for (const auto& s : sets) {
    std::vector<size_t> order(s.exposures.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.exposures[a] < s.exposures[b]; });
    const size_t n = static_cast<size_t>(s.width) * s.height * 3;
    for (size_t o = 0; o + 1 < order.size(); ++o) {
      const size_t j = order[o], jk = order[o + 1];
      const double rho = s.exposures[jk] / s.exposures[j];
      if (!(rho > 1.05)) continue;
      for (size_t v = 0; v < n; v += stride) {
        const int zj = s.codes[j][v], zk = s.codes[jk][v];
        if (zj < lo || zj > hi || zk < lo || zk > hi) continue;
        const int c = static_cast<int>(v % 3);
        const double Lj = q0.x[c][zj] * k, Lk = q0.x[c][zk] * k;
        const double d = Lk - rho * Lj;
        // q0 was built with a zero model: its variance is the quantisation term alone.
        const double q = (q0.var[c][zk] + rho * rho * q0.var[c][zj]) * k * k;
        rows.push_back({Lk + rho * rho * Lj, Lk + rho * rho * Lj, 1 + rho * rho, Lk * Lk + rho * rho * Lj * Lj, d * d, q});
      }
    }
  }
  return rows;
}

}  // namespace

NoiseModel estimate_noise(std::span<const BracketImages> sets, const ResponseCurve& curve, const NoiseOverrides& o) {
  NoiseModel m;
  const CodeNoise q0 = code_noise(curve, NoiseModel{});
  std::vector<Row> rows = pair_rows(sets, curve, q0);
  const std::array<double, 3> fixed = {o.gain > 0 ? 1 / o.gain : -1, o.read_noise >= 0 ? o.read_noise * o.read_noise : -1,
                                       -1};
  Eigen::Vector3d p(fixed[0] >= 0 ? fixed[0] : 0, fixed[1] >= 0 ? fixed[1] : 0, 0);
  const int nbins = 24;
  if (rows.size() >= static_cast<size_t>(nbins) * 20) {
    std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.level < b.level; });
    Eigen::MatrixXd A(nbins, 3);
    Eigen::VectorXd y(nbins);
    for (int bin = 0; bin < nbins; ++bin) {
      const size_t r0 = rows.size() * bin / nbins, r1 = rows.size() * (bin + 1) / nbins;
      std::vector<double> d2;
      double a = 0, b = 0, c = 0, q = 0;
      for (size_t r = r0; r < r1; ++r) d2.push_back(rows[r].d2), a += rows[r].a, b += rows[r].b, c += rows[r].c, q += rows[r].q;
      const double cnt = static_cast<double>(r1 - r0);
      std::nth_element(d2.begin(), d2.begin() + d2.size() / 2, d2.end());
      // Median of a chi-square with one degree of freedom: 0.4549 sigma^2.
      const double var = d2[d2.size() / 2] / 0.4549 - q / cnt;
      const double target = std::max(var, 0.25 * q / cnt + 1e-12);
      A(bin, 0) = a / cnt / target, A(bin, 1) = b / cnt / target, A(bin, 2) = c / cnt / target;
      y[bin] = std::max(var, 0.0) / target;
    }
    p = nnls3(A, y, fixed);
  }
  m.gain = p[0] > 0 ? 1 / p[0] : 1e9;  // no shot noise measurable: a very large gain
  m.read_noise = std::sqrt(p[1]);
  m.relative = std::sqrt(p[2]);
  const bool given = o.gain > 0 || o.read_noise >= 0;
  const bool all_given = o.gain > 0 && o.read_noise >= 0;
  m.source = all_given ? "given" : given ? "estimated+given" : "estimated";
  return m;
}

}  // namespace pf
