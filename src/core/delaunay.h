#pragma once
// 2D Delaunay triangulation (CGAL underneath, compiled in its own library) and fast point location
// over any triangle set in the plane.
#include <array>
#include <optional>
#include <span>
#include <vector>

#include "core/vec.h"

namespace pf {

using Triangle = std::array<int, 3>;  // indices into the point array, counter-clockwise

// Co-circular configurations (a regular grid's cells) are resolved by a fixed tiny shear, so every
// cell of a grid is split on the same diagonal and the result does not depend on insertion order.
// Duplicate points are ignored (their index never appears). Fewer than three non-collinear points
// give no triangles.
std::vector<Triangle> delaunay_triangulate(std::span<const Vec2> points);

// Convex hull of points, counter-clockwise, as indices (CGAL).
std::vector<int> convex_hull_2d(std::span<const Vec2> points);
double polygon_area(std::span<const Vec2> points, std::span<const int> ring);

struct TriangleHit {
  int triangle = -1;
  double b0 = 0, b1 = 0, b2 = 0;  // barycentrics of the triangle's vertices 0, 1, 2
};

// Uniform-grid bucketing of triangles by bounding box: constant-time locate for well-shaped meshes,
// which is all the fields need (millions of queries a second).
class TriangleLocator {
 public:
  TriangleLocator() = default;
  TriangleLocator(std::vector<Vec2> points, std::vector<Triangle> triangles);
  std::optional<TriangleHit> locate(Vec2 p) const;
  const std::vector<Triangle>& triangles() const { return tris_; }
  const std::vector<Vec2>& points() const { return pts_; }
  bool empty() const { return tris_.empty(); }

 private:
  std::vector<Vec2> pts_;
  std::vector<Triangle> tris_;
  Vec2 lo_, hi_;
  int nx_ = 0, ny_ = 0;
  double inv_cx_ = 0, inv_cy_ = 0;
  std::vector<int> cell_start_, cell_tris_;
};

}  // namespace pf
