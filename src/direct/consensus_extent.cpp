#include "direct/consensus_extent.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "direct/hull_filter.h"

namespace pf {

Vec2 polygon_centroid(const std::vector<Vec2>& poly, double* area) {
  double a = 0;
  Vec2 c;
  for (size_t i = 0, n = poly.size(); i < n; ++i) {
    const Vec2 p = poly[i], q = poly[(i + 1) % n];
    double w = cross(p, q);
    a += w;
    c = c + (p + q) * w;
  }
  *area = 0.5 * std::abs(a);
  if (std::abs(a) < 1e-300) {
    Vec2 m;
    for (auto p : poly) m = m + p;
    return poly.empty() ? m : m * (1.0 / poly.size());
  }
  return c * (1.0 / (3 * a));
}

namespace {
std::vector<Vec2> hull_of(const std::vector<Vec2>& pts) {
  std::vector<Vec2> out;
  if (pts.size() < 3) return pts;
  for (int h : convex_hull_filtered(pts)) out.push_back(pts[h]);
  return out;
}
}  // namespace

Footprint grown_footprint(const std::vector<Vec2>& q, double grow) {
  // The Minkowski sum of the hull with an octagon of radius `grow`: exact for any hull, including
  // one or two distinct points (a light one pixel wide).
  std::vector<Vec2> h = hull_of(q), pts;
  pts.reserve(h.size() * 8);
  for (const Vec2& v : h)
    for (int k = 0; k < 8; ++k) {
      double a = (k + 0.5) * M_PI / 4;
      pts.push_back(v + Vec2(std::cos(a), std::sin(a)) * grow);
    }
  Footprint f;
  f.polygon = grow > 0 ? hull_of(pts) : h;
  return f;
}

namespace {
// The x-interval of a convex polygon on the line of ordinate y (false: no crossing).
bool row_interval(const std::vector<Vec2>& p, double y, double* xl, double* xr) {
  *xl = INFINITY, *xr = -INFINITY;
  for (size_t i = 0, n = p.size(); i < n; ++i) {
    const Vec2 a = p[i], b = p[(i + 1) % n];
    if ((a.y - y) * (b.y - y) > 0 || a.y == b.y) continue;
    double x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
    *xl = std::min(*xl, x), *xr = std::max(*xr, x);
  }
  return *xl <= *xr;
}

// The interval [lo, hi] in which `need` of the ranges [mins_k, maxs_k] can overlap.
bool overlap_range(std::vector<double> mins, std::vector<double> maxs, int need, double* lo, double* hi) {
  std::sort(mins.begin(), mins.end());
  std::sort(maxs.begin(), maxs.end(), std::greater<>());
  *lo = mins[need - 1], *hi = maxs[need - 1];
  return *lo <= *hi;
}

// The consensus region for one `need`; empty when no cell is covered that often.
std::vector<Vec2> covered_region(const std::vector<const Footprint*>& fs, int need, int cells) {
  std::vector<double> x0, x1, y0, y1;
  for (const auto* f : fs) {
    double a = INFINITY, b = -INFINITY, c = INFINITY, d = -INFINITY;
    for (const Vec2& v : f->polygon) a = std::min(a, v.x), b = std::max(b, v.x), c = std::min(c, v.y), d = std::max(d, v.y);
    x0.push_back(a), x1.push_back(b), y0.push_back(c), y1.push_back(d);
  }
  double xa, xb, ya, yb;
  if (!overlap_range(x0, x1, need, &xa, &xb) || !overlap_range(y0, y1, need, &ya, &yb)) return {};
  const double cell = std::max({xb - xa, yb - ya, 1e-12}) / cells;
  const int nx = static_cast<int>(std::ceil((xb - xa) / cell)) + 1, ny = static_cast<int>(std::ceil((yb - ya) / cell)) + 1;
  std::vector<int> cov(static_cast<size_t>(nx + 1) * ny, 0);  // per row: a difference array
  for (const auto* f : fs)
    for (int j = 0; j < ny; ++j) {
      double xl, xr;
      if (!row_interval(f->polygon, ya + (j + 0.5) * cell, &xl, &xr)) continue;
      int i0 = std::max(0, static_cast<int>(std::ceil((xl - xa) / cell - 0.5)));
      int i1 = std::min(nx - 1, static_cast<int>(std::floor((xr - xa) / cell - 0.5)));
      if (i0 > i1) continue;
      cov[static_cast<size_t>(j) * (nx + 1) + i0] += 1;
      cov[static_cast<size_t>(j) * (nx + 1) + i1 + 1] -= 1;
    }
  std::vector<Vec2> corners;
  for (int j = 0; j < ny; ++j) {
    int run = 0, first = -1, last = -1;
    for (int i = 0; i < nx; ++i) {
      run += cov[static_cast<size_t>(j) * (nx + 1) + i];
      if (run >= need) last = i, first = first < 0 ? i : first;
    }
    if (first < 0) continue;
    const double y = ya + j * cell;
    for (int i : {first, last + 1}) corners.push_back({xa + i * cell, y}), corners.push_back({xa + i * cell, y + cell});
  }
  return corners.empty() ? corners : hull_of(corners);
}
}  // namespace

ConsensusExtent consensus_extent(const std::vector<Footprint>& footprints, int cells) {
  std::vector<const Footprint*> fs;
  for (const auto& f : footprints)
    if (!f.polygon.empty()) fs.push_back(&f);
  ConsensusExtent out;
  if (fs.empty()) return out;
  for (int need = std::max<int>(1, (static_cast<int>(fs.size()) + 1) / 2); need >= 1; --need) {
    out.hull = covered_region(fs, need, std::max(8, cells));
    if (out.hull.empty()) continue;
    out.need = need;
    break;
  }
  out.centroid = polygon_centroid(out.hull, &out.area);
  return out;
}

}  // namespace pf
