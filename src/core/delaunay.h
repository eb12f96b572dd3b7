#pragma once
// 2D Delaunay triangulation (CGAL underneath, compiled in its own library) and fast point location
// over any triangle set in the plane.
#include <array>
#include <optional>
#include <span>
#include <vector>

#include "core/delaunay_types.h"
#include "core/fast_locator.h"
#include "core/vec.h"

namespace pf {

// Co-circular configurations (a regular grid's cells) are resolved by a fixed tiny shear, so every
// cell of a grid is split on the same diagonal and the result does not depend on insertion order.
// Duplicate points are ignored (their index never appears). Fewer than three non-collinear points
// give no triangles.
std::vector<Triangle> delaunay_triangulate(std::span<const Vec2> points);

// Convex hull of points, counter-clockwise, as indices (CGAL).
std::vector<int> convex_hull_2d(std::span<const Vec2> points);
double polygon_area(std::span<const Vec2> points, std::span<const int> ring);

// Point location over any triangle set in the plane: keeps the points and triangles and answers
// locate() with the FastTriangleLocator grid (constant time, millions of queries a second).
class TriangleLocator {
 public:
  TriangleLocator() = default;
  TriangleLocator(std::vector<Vec2> points, std::vector<Triangle> triangles)
      : pts_(std::move(points)), tris_(std::move(triangles)), fast_(pts_, tris_) {}
  std::optional<TriangleHit> locate(Vec2 p) const { return fast_.locate(p); }
  const FastTriangleLocator& fast() const { return fast_; }
  const std::vector<Triangle>& triangles() const { return tris_; }
  const std::vector<Vec2>& points() const { return pts_; }
  bool empty() const { return tris_.empty(); }

 private:
  std::vector<Vec2> pts_;
  std::vector<Triangle> tris_;
  FastTriangleLocator fast_;
};

}  // namespace pf
