#include "export/emitter_variation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Dense>

namespace pf {
namespace {

struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

// Each fan triangle (p0, pi, pi+1) of the polygon cut into n x n similar triangles, n chosen so that
// the triangles are of about equal area over the polygon. The orientation of (p0, pi, pi+1) is kept.
Mesh subdivide(const std::vector<Vec3>& poly, int target) {
  Mesh m;
  const double total = 0.5 * length(newell_normal(poly));
  if (poly.size() < 3 || !(total > 0)) return m;
  for (size_t f = 1; f + 1 < poly.size(); ++f) {
    const Vec3 a = poly[0], ab = poly[f] - a, ac = poly[f + 1] - a;
    const double tri = 0.5 * length(cross(ab, ac));
    if (!(tri > 0)) continue;
    const int n = std::max(1, static_cast<int>(std::lround(std::sqrt(target * tri / total))));
    const int base = static_cast<int>(m.vertices.size());
    auto idx = [&](int i, int j) { return base + j * (n + 1) - j * (j - 1) / 2 + i; };  // row j holds n + 1 - j
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i + j <= n; ++i) m.vertices.push_back(a + ab * (double(i) / n) + ac * (double(j) / n));
    for (int j = 0; j < n; ++j)
      for (int i = 0; i + j < n; ++i) {
        m.triangles.push_back({idx(i, j), idx(i + 1, j), idx(i, j + 1)});
        if (i + j + 1 < n) m.triangles.push_back({idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)});
      }
  }
  return m;
}

// The field's radiance at p (on the cluster's plane) averaged over the probes that see the front and
// get light from it; nullopt outside the cluster's triangulation or where no probe gets any.
std::optional<Rgb> mean_field_radiance(const DirectLight& d, int ci, const Vec3& p, const Vec3& emit) {
  const DirectCluster& c = d.clusters()[ci];
  auto hit = d.locate(ci, c.frame.to_plane(p));
  if (!hit) return std::nullopt;
  Rgb sum(0.0f);
  int n = 0;
  for (const Vec2& xy : d.probe_xy()) {
    const Vec3 x = d.plane().from_plane(xy);
    if (dot(p - x, emit) >= 0) continue;
    Rgb v = d.cluster_value(ci, x, *hit);
    if (!(luminance(v) > 0)) continue;  // a blocked view: the direction factor carries it
    sum += v, ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / static_cast<float>(n);
}

// R per vertex before scaling: the field's mean radiance; where it has none (the extent reaches past
// the representative points' triangulation), that of the nearest vertex that has one.
std::vector<Rgb> vertex_profile(const DirectLight& d, int ci, const Mesh& m, const Vec3& emit) {
  std::vector<std::optional<Rgb>> got;
  for (const Vec3& p : m.vertices) got.push_back(mean_field_radiance(d, ci, p, emit));
  std::vector<Rgb> out(m.vertices.size(), Rgb(1.0f));
  for (size_t i = 0; i < got.size(); ++i) {
    if (got[i]) {
      out[i] = *got[i];
      continue;
    }
    double best = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < got.size(); ++k) {
      Vec3 dv = m.vertices[k] - m.vertices[i];
      if (got[k] && dot(dv, dv) < best) best = dot(dv, dv), out[i] = *got[k];
    }
  }
  return out;
}

// Four points a triangle (the centroids of its four midpoint sub-triangles; exact for linear R):
// f(point, its share of the area, R interpolated there) for every one. The fit and rig_irradiance
// integrate over the emitter with the same rule.
template <class F>
void for_each_area_point(const std::vector<Vec3>& vertices, const std::vector<std::array<int, 3>>& triangles,
                         const std::vector<Rgb>& values, F&& f) {
  static constexpr double kW[4][3] = {{2. / 3, 1. / 6, 1. / 6}, {1. / 6, 2. / 3, 1. / 6}, {1. / 6, 1. / 6, 2. / 3},
                                      {1. / 3, 1. / 3, 1. / 3}};
  for (const auto& t : triangles) {
    const Vec3 &a = vertices[t[0]], &b = vertices[t[1]], &c = vertices[t[2]];
    const double area = 0.5 * length(cross(b - a, c - a)) / 4;
    for (const auto& w : kW)
      f(a * w[0] + b * w[1] + c * w[2], area,
        values[t[0]] * float(w[0]) + values[t[1]] * float(w[1]) + values[t[2]] * float(w[2]));
  }
}

struct Point {
  Vec3 p;
  double area;
  Rgb profile;
  std::optional<TriangleHit> hit;  // in the cluster's triangulation
};

std::vector<Point> area_points(const DirectLight& d, int ci, const Mesh& m, const std::vector<Rgb>& prof) {
  std::vector<Point> out;
  const DirectCluster& c = d.clusters()[ci];
  for_each_area_point(m.vertices, m.triangles, prof, [&](const Vec3& p, double area, const Rgb& r) {
    out.push_back({p, area, r, d.locate(ci, c.frame.to_plane(p))});
  });
  return out;
}

// The cells' span: the outer cell centres on the probes' bounding box. Beyond the probes the field
// takes the nearest probe's value; the texture's EXTEND holds the outer cells' values just so.
void stage_box(const std::vector<Vec2>& xy, int grid, Vec2* lo, Vec2* hi) {
  *lo = Vec2(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  *hi = *lo * -1.0;
  for (const Vec2& q : xy) {
    lo->x = std::min(lo->x, q.x), lo->y = std::min(lo->y, q.y);
    hi->x = std::max(hi->x, q.x), hi->y = std::max(hi->y, q.y);
  }
  const Vec2 half = (*hi - *lo) * (0.5 / std::max(1, grid - 1));
  *lo = *lo - half, *hi = *hi + half;
}

// F_j: the field's irradiance at probe j over R's (nullopt where R sends none: the probe is behind).
std::vector<std::optional<double>> probe_factors(const DirectLight& d, int ci, const std::vector<Point>& pts,
                                                 const Vec3& emit) {
  std::vector<std::optional<double>> out;
  const CapturePlane& plane = d.plane();
  for (const Vec2& xy : d.probe_xy()) {
    const Vec3 x = plane.from_plane(xy);
    double field = 0, rig = 0;
    for (const Point& p : pts) {
      const double w = seen_weight(plane, nullptr, xy, x, p.p, p.area, emit);
      if (w <= 0) continue;
      rig += w * luminance(p.profile);
      if (p.hit) field += w * luminance(d.cluster_value(ci, x, *p.hit));
    }
    out.push_back(rig > 0 ? std::optional<double>(field / rig) : std::nullopt);
  }
  return out;
}

struct Known {
  std::vector<Vec2> xy;
  std::vector<double> f;
};

// Local linear regression of F at s with a Gaussian kernel of width sigma (infinite: one plane fitted
// to all), leaving out probe `skip` (-1: none). Linear, not a weighted mean, so that a trend over
// the stage is not flattened at its border. Too few probes in reach: the weighted mean.
double local_linear(const Known& k, double sigma, Vec2 s, int skip = -1) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double wsum = 0, fsum = 0;
  for (size_t j = 0; j < k.xy.size(); ++j) {
    if (static_cast<int>(j) == skip) continue;
    const Vec2 r = k.xy[j] - s;
    const double w = std::isinf(sigma) ? 1.0 : std::exp(-0.5 * dot(r, r) / (sigma * sigma));
    const Eigen::Vector3d u(1, r.x, r.y);
    a += w * u * u.transpose(), b += w * k.f[j] * u;
    wsum += w, fsum += w * k.f[j];
  }
  if (!(wsum > 0)) return 1;
  Eigen::LDLT<Eigen::Matrix3d> ldlt(a);
  if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-9) return ldlt.solve(b)[0];
  return fsum / wsum;
}

// The kernel width by leave-one-probe-out cross-validation over widths of 0.5 to 8 median probe
// spacings and infinity: the field's F holds the light's real variation with direction (a shade, a
// real blocker) and its per-probe measurement noise (a small light's pixel coverage varies from
// probe to probe by 10-20%); only a width that predicts the probes left out keeps the first without
// the second. Breiman's one-standard-error rule: the smoothest width whose error is within one
// standard error of the best one's, since with tens of probes the errors of nearby widths differ by
// less than their own noise.
double choose_width(const Known& k) {
  std::vector<double> nn;
  for (size_t i = 0; i < k.xy.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < k.xy.size(); ++j)
      if (i != j) best = std::min(best, length(k.xy[i] - k.xy[j]));
    nn.push_back(best);
  }
  std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
  const double h = nn[nn.size() / 2], n = static_cast<double>(k.xy.size());
  struct Score {
    double sigma, mean, se;
  };
  std::vector<Score> scores;
  for (double m : {0.0, 8.0, 4.0, 3.0, 2.0, 1.5, 1.0, 0.75, 0.5}) {  // from the smoothest
    const double sigma = m == 0 ? std::numeric_limits<double>::infinity() : m * h;
    double sum = 0, sum2 = 0;
    for (size_t j = 0; j < k.xy.size(); ++j) {
      const double e = local_linear(k, sigma, k.xy[j], static_cast<int>(j)) - k.f[j];
      sum += e * e, sum2 += e * e * e * e;
    }
    const double mean = sum / n;
    scores.push_back({sigma, mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n)});
  }
  const Score best = *std::min_element(scores.begin(), scores.end(),
                                       [](const Score& a, const Score& b) { return a.mean < b.mean; });
  for (const Score& sc : scores)
    if (sc.mean <= best.mean + best.se) return sc.sigma;
  return best.sigma;
}

// D per cell: F smoothed at the cell's centre (never negative).
std::vector<float> direction_grid(const DirectLight& d, int ci, const std::vector<Point>& pts, const Vec3& emit,
                                  EmitterVariation* v) {
  Known k;
  const auto f = probe_factors(d, ci, pts, emit);
  for (size_t j = 0; j < f.size(); ++j)
    if (f[j]) k.xy.push_back(d.probe_xy()[j]), k.f.push_back(*f[j]);
  if (k.xy.size() < 4) return std::vector<float>(static_cast<size_t>(v->grid) * v->grid, 1.0f);
  v->width = choose_width(k);
  std::vector<float> out;
  for (int j = 0; j < v->grid; ++j)
    for (int i = 0; i < v->grid; ++i) {
      const Vec2 s(v->lo.x + (v->hi.x - v->lo.x) * (i + 0.5) / v->grid,
                   v->lo.y + (v->hi.y - v->lo.y) * (j + 0.5) / v->grid);
      out.push_back(static_cast<float>(std::max(0.0, local_linear(k, v->width, s))));
    }
  return out;
}

// The last scale per channel: the rig's mean irradiance at the probes (through the occluder layer,
// which the rig carries as geometry) equals the cluster's measured power.
Rgb power_scale(const DirectLight& d, int ci, const std::vector<Point>& pts, const Vec3& emit,
                const EmitterVariation& v) {
  const CapturePlane& plane = d.plane();
  const OccluderLayer* layer = d.occluders() ? d.occluders()->of_cluster(ci) : nullptr;
  double g[3] = {0, 0, 0};
  for (const Vec2& xy : d.probe_xy()) {
    const Vec3 x = plane.from_plane(xy);
    const double dir = v.direction_at(xy);
    for (const Point& p : pts) {
      const double w = dir * seen_weight(plane, layer, xy, x, p.p, p.area, emit);
      g[0] += w * p.profile.r, g[1] += w * p.profile.g, g[2] += w * p.profile.b;
    }
  }
  const double n = std::max<size_t>(1, d.probe_xy().size());
  const Rgb& pw = d.clusters()[ci].power;
  auto ratio = [&](float power, double gc) { return gc > 0 ? static_cast<float>(power / (gc / n)) : 0.0f; };
  return Rgb(ratio(pw.r, g[0]), ratio(pw.g, g[1]), ratio(pw.b, g[2]));
}

}  // namespace

float EmitterVariation::direction_at(Vec2 s) const {
  if (grid <= 1 || direction.size() != static_cast<size_t>(grid) * grid) return direction.empty() ? 1.0f : direction[0];
  auto coord = [&](double q, double a, double b, int* i0, double* t) {
    double f = std::clamp((q - a) / (b - a) * grid - 0.5, 0.0, grid - 1.0);
    *i0 = std::min(static_cast<int>(f), grid - 2);
    *t = f - *i0;
  };
  int i, j;
  double tx, ty;
  coord(s.x, lo.x, hi.x, &i, &tx);
  coord(s.y, lo.y, hi.y, &j, &ty);
  auto at = [&](int a, int b) { return static_cast<double>(direction[static_cast<size_t>(b) * grid + a]); };
  return static_cast<float>((at(i, j) * (1 - tx) + at(i + 1, j) * tx) * (1 - ty) +
                            (at(i, j + 1) * (1 - tx) + at(i + 1, j + 1) * tx) * ty);
}

EmitterVariation fit_variation(const DirectLight& d, int ci, const RigEmitter& e, const VariationOptions& o) {
  EmitterVariation v;
  Mesh m = subdivide(e.polygon, o.triangles);
  std::vector<Rgb> prof = vertex_profile(d, ci, m, e.normal);
  std::vector<Point> pts = area_points(d, ci, m, prof);
  v.grid = std::max(2, o.grid);
  stage_box(d.probe_xy(), v.grid, &v.lo, &v.hi);
  if (!(v.hi.x > v.lo.x && v.hi.y > v.lo.y)) v.grid = 1;  // probes on a line: no stage to map
  v.direction = v.grid > 1 ? direction_grid(d, ci, pts, e.normal, &v) : std::vector<float>{1.0f};
  const Rgb scale = power_scale(d, ci, pts, e.normal, v);
  for (Rgb& r : prof) r = Rgb(r.r * scale.r, r.g * scale.g, r.b * scale.b);
  v.vertices = std::move(m.vertices);
  v.triangles = std::move(m.triangles);
  v.radiance = std::move(prof);
  return v;
}

Rgb rig_irradiance(const EmitterVariation& v, const Vec3& emit, const CapturePlane& plane, const Vec3& x) {
  Rgb sum(0.0f);
  for_each_area_point(v.vertices, v.triangles, v.radiance, [&](const Vec3& p, double area, const Rgb& r) {
    const Vec3 dv = p - x;
    const double r2 = dot(dv, dv), cos_s = -dot(dv, emit) / std::sqrt(r2);
    if (!(r2 > 0) || cos_s <= 0) return;
    Vec2 s;
    if (!plane.intersect_line(p, x - p, &s)) s = plane.to_plane(x);
    sum += r * static_cast<float>(v.direction_at(s) * area * cos_s / r2);
  });
  return sum;
}

}  // namespace pf
