#include "eval/metrics.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace pf {

std::array<double, 5> probe_irradiance(const Image& img, const SphereMap& map, const Mat3& R) {
  static const Vec3 normals[5] = {{0, 0, 1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  std::array<double, 5> e{};
  const bool rot = !R.is_identity();
  for (int r = 0; r < map.height(); ++r)
    for (int c = 0; c < map.width(); ++c) {
      if (!map.pixel_valid(c, r)) continue;
      Vec3 w = map.pixel_direction(c, r);
      if (rot) w = R * w;
      double wy = map.pixel_solid_angle(c, r) * luminance(img.at(c, r));
      for (int k = 0; k < 5; ++k) e[k] += wy * std::max(0.0, dot(normals[k], w));
    }
  return e;
}

ProbeErrors probe_errors(const Image& pred, const Image& truth, const SphereMap& map, const Mat3& R) {
  ProbeErrors out;
  const int W = map.width(), H = map.height();
  const size_t n = static_cast<size_t>(W) * H;
  std::vector<double> yp(n), yt(n), sa(n);
  std::vector<double> valid_yt;
  valid_yt.reserve(n);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      size_t i = static_cast<size_t>(r) * W + c;
      bool ok = map.pixel_valid(c, r);
      sa[i] = ok ? map.pixel_solid_angle(c, r) : 0.0;
      yp[i] = luminance(pred.pixels[i]);
      yt[i] = luminance(truth.pixels[i]);
      if (ok) valid_yt.push_back(yt[i]);
    }
  // The plain (unweighted) median of the truth's luminance.
  double median = 0;
  if (!valid_yt.empty()) {
    size_t mid = valid_yt.size() / 2;
    std::nth_element(valid_yt.begin(), valid_yt.begin() + mid, valid_yt.end());
    median = valid_yt[mid];
    if (valid_yt.size() % 2 == 0) {
      double lower = *std::max_element(valid_yt.begin(), valid_yt.begin() + mid);
      median = 0.5 * (median + lower);
    }
  }
  const double level = 50.0 * median;
  double num_all = 0, den_all = 0, num_d = 0, den_d = 0;
  std::vector<char> in_d(n, 0);
  for (size_t i = 0; i < n; ++i) {
    double diff = sa[i] * std::abs(yp[i] - yt[i]);
    num_all += diff;
    den_all += sa[i] * yt[i];
    if (yt[i] > level || yp[i] > level) {
      in_d[i] = 1;
      num_d += diff;
    }
    if (yt[i] > level) den_d += sa[i] * yt[i];
  }
  out.total = den_all > 0 ? num_all / den_all : (num_all > 0 ? 1.0 : 0.0);
  if (den_d > 0) out.direct = num_d / den_d;
  double num_b = 0, den_b = 0;
  for (int by = 0; by + 4 <= H; by += 4)
    for (int bx = 0; bx + 4 <= W; bx += 4) {
      double sp = 0, st = 0;
      bool direct_block = false;
      for (int r = by; r < by + 4 && !direct_block; ++r)
        for (int c = bx; c < bx + 4; ++c) {
          size_t i = static_cast<size_t>(r) * W + c;
          if (in_d[i]) {
            direct_block = true;
            break;
          }
          sp += sa[i] * yp[i];
          st += sa[i] * yt[i];
        }
      if (direct_block) continue;
      num_b += std::abs(sp - st);
      den_b += st;
    }
  out.indirect = den_b > 0 ? num_b / den_b : 0.0;
  out.irradiance_pred = probe_irradiance(pred, map, R);
  out.irradiance_true = probe_irradiance(truth, map, R);
  return out;
}

EvalSummary summarise(std::vector<ProbeErrors> probes) {
  EvalSummary s;
  s.probes = std::move(probes);
  if (s.probes.empty()) return s;
  double dsum = 0;
  int dn = 0;
  std::array<double, 5> num{}, den{};
  for (const auto& p : s.probes) {
    s.total += p.total;
    s.indirect += p.indirect;
    if (p.direct) dsum += *p.direct, ++dn;
    for (int k = 0; k < 5; ++k) {
      num[k] += std::abs(p.irradiance_pred[k] - p.irradiance_true[k]);
      den[k] += p.irradiance_true[k];
    }
  }
  s.total /= s.probes.size();
  s.indirect /= s.probes.size();
  if (dn) s.direct = dsum / dn;
  s.irradiance_mean = 0;
  for (int k = 0; k < 5; ++k) {
    s.irradiance[k] = den[k] > 0 ? num[k] / den[k] : 0.0;
    s.irradiance_mean += s.irradiance[k] / 5.0;
  }
  return s;
}

std::string eval_json(const EvalSummary& s) {
  using nlohmann::json;
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json j;
  j["probes"] = json::array();
  for (const auto& p : s.probes)
    j["probes"].push_back({{"id", p.id}, {"total", p.total}, {"direct", opt(p.direct)}, {"indirect", p.indirect}});
  j["mean"] = {{"total", s.total}, {"direct", opt(s.direct)}, {"indirect", s.indirect}};
  json irr;
  for (int k = 0; k < 5; ++k) irr[kIrradianceNormals[k]] = s.irradiance[k];
  irr["mean"] = s.irradiance_mean;
  j["irradiance"] = irr;
  if (s.scale) j["scale"] = *s.scale;
  return j.dump(1);
}

std::string eval_table(const EvalSummary& s, const std::string& field) {
  auto d = [](const std::optional<double>& v) { return v ? fmt::format("{:8.4f}", *v) : std::string("       -"); };
  std::string out = fmt::format("field {}: {} held-out probes\n{:<12} {:>8} {:>8} {:>8}\n", field,
                                s.probes.size(), "probe", "total", "direct", "indirect");
  for (const auto& p : s.probes)
    out += fmt::format("{:<12} {:8.4f} {} {:8.4f}\n", p.id, p.total, d(p.direct), p.indirect);
  out += fmt::format("{:<12} {:8.4f} {} {:8.4f}\n", "mean", s.total, d(s.direct), s.indirect);
  out += "irradiance  ";
  for (int k = 0; k < 5; ++k) out += fmt::format(" {} {:.4f}", kIrradianceNormals[k], s.irradiance[k]);
  out += fmt::format("  mean {:.4f}\n", s.irradiance_mean);
  return out;
}

}  // namespace pf
