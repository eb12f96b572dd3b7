#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/convex_hull_2.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/delaunay.h"

namespace pf {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb>;
using DT = CGAL::Delaunay_triangulation_2<K, Tds>;
}  // namespace

std::vector<Triangle> delaunay_triangulate(std::span<const Vec2> points) {
  if (points.size() < 3) return {};
  double lo_y = points[0].y, hi_y = points[0].y, lo_x = points[0].x, hi_x = points[0].x;
  for (const auto& p : points) {
    lo_x = std::min(lo_x, p.x), hi_x = std::max(hi_x, p.x);
    lo_y = std::min(lo_y, p.y), hi_y = std::max(hi_y, p.y);
  }
  double extent = std::max(hi_x - lo_x, hi_y - lo_y);
  if (!(extent > 0)) return {};
  // A shear x' = x + eps*y makes every grid cell a parallelogram whose shorter diagonal is the same
  // one in every cell, so exact predicates then see no ties.
  const double eps = 1e-7;
  std::vector<std::pair<K::Point_2, int>> pts;
  pts.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    double x = (points[i].x - lo_x) / extent, y = (points[i].y - lo_y) / extent;
    pts.emplace_back(K::Point_2(x + eps * y, y), static_cast<int>(i));
  }
  DT dt;
  dt.insert(pts.begin(), pts.end());
  std::vector<Triangle> out;
  if (dt.dimension() < 2) return out;
  // Rounding of the shear can make points on a straight hull edge very slightly non-collinear,
  // which leaves needle triangles along the hull: drop faces with a negligible area.
  const double min_area = 1e-9 * extent * extent;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    Triangle t{f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()};
    double area = 0.5 * std::abs(cross(points[t[1]] - points[t[0]], points[t[2]] - points[t[0]]));
    if (area > min_area) out.push_back(t);
  }
  // CGAL's face order follows its internal memory layout; sort for a canonical result.
  for (auto& t : out) std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<int> convex_hull_2d(std::span<const Vec2> points) {
  std::vector<std::pair<K::Point_2, int>> pts;
  std::vector<K::Point_2> raw;
  raw.reserve(points.size());
  for (const auto& p : points) raw.emplace_back(p.x, p.y);
  std::vector<K::Point_2> hull;
  CGAL::convex_hull_2(raw.begin(), raw.end(), std::back_inserter(hull));
  // Map hull points back to indices (first match).
  std::vector<int> idx(points.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return points[a].x < points[b].x || (points[a].x == points[b].x && points[a].y < points[b].y);
  });
  std::vector<int> ring;
  ring.reserve(hull.size());
  for (const auto& h : hull) {
    auto it = std::lower_bound(idx.begin(), idx.end(), 0, [&](int a, int) {
      return points[a].x < h.x() || (points[a].x == h.x() && points[a].y < h.y());
    });
    if (it != idx.end()) ring.push_back(*it);
  }
  return ring;
}

}  // namespace pf
