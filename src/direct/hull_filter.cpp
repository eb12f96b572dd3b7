#include "direct/hull_filter.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "core/delaunay.h"

namespace pf {

std::vector<int> hull_candidates(std::span<const Vec2> p) {
  const int n = static_cast<int>(p.size());
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  if (n < 64) return all;
  // Extremes in counter-clockwise order: bottom, bottom-right, right, top-right, top, top-left,
  // left, bottom-left.
  std::array<int, 8> e{};
  e.fill(0);
  for (int i = 1; i < n; ++i) {
    const Vec2 a = p[i];
    auto better = [&](int k, double va, double vb) { if (va < vb) e[k] = i; };
    better(0, a.y, p[e[0]].y);
    better(1, -(a.x - a.y), -(p[e[1]].x - p[e[1]].y));
    better(2, -a.x, -p[e[2]].x);
    better(3, -(a.x + a.y), -(p[e[3]].x + p[e[3]].y));
    better(4, -a.y, -p[e[4]].y);
    better(5, a.x - a.y, p[e[5]].x - p[e[5]].y);
    better(6, a.x, p[e[6]].x);
    better(7, a.x + a.y, p[e[7]].x + p[e[7]].y);
  }
  std::vector<Vec2> poly;
  for (int k = 0; k < 8; ++k) {
    Vec2 v = p[e[k]];
    if (!poly.empty() && poly.back().x == v.x && poly.back().y == v.y) continue;
    poly.push_back(v);
  }
  while (poly.size() > 1 && poly.back().x == poly.front().x && poly.back().y == poly.front().y) poly.pop_back();
  if (poly.size() < 3) return all;
  double ext = 0;
  for (const auto& v : poly) ext = std::max({ext, std::abs(v.x - poly[0].x), std::abs(v.y - poly[0].y)});
  if (!(ext > 0) || !std::isfinite(ext)) return all;
  // Strictly inside every edge by a margin many orders above the rounding of cross() (~1e-16 of
  // ext^2): the octagon's vertices are input points, so nothing dropped can be a hull vertex.
  const double margin = 1e-9 * ext * ext;
  const size_t m = poly.size();
  std::vector<char> keep(n, 1);
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 4096), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      bool inside = true;
      for (size_t k = 0; k < m && inside; ++k) {
        const Vec2 a = poly[k], b = poly[(k + 1) % m];
        inside = cross(b - a, p[i] - a) > margin;
      }
      keep[i] = inside ? 0 : 1;
    }
  });
  std::vector<int> out;
  for (int i = 0; i < n; ++i)
    if (keep[i]) out.push_back(i);
  return out;
}

std::vector<int> convex_hull_filtered(std::span<const Vec2> p) {
  std::vector<int> cand = hull_candidates(p);
  if (cand.size() == p.size()) return convex_hull_2d(p);
  std::vector<Vec2> sub(cand.size());
  for (size_t k = 0; k < cand.size(); ++k) sub[k] = p[cand[k]];
  std::vector<int> h = convex_hull_2d(sub);
  for (int& i : h) i = cand[i];
  return h;
}

}  // namespace pf
