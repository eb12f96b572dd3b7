#pragma once
// The grid behind TriangleLocator::locate, the hot loop of every field's Li. Cells are fine (about 4
// per triangle), a triangle is bucketed only in the cells it really overlaps (separating-axis test, so
// the long thin hull triangles of a light cluster do not fill whole rows), and barycentrics are
// precomputed affine functions (4 multiplies per test).
#include <optional>
#include <vector>

#include "core/delaunay_types.h"
#include "core/vec.h"

namespace pf {

class FastTriangleLocator {
 public:
  FastTriangleLocator() = default;
  FastTriangleLocator(const std::vector<Vec2>& points, const std::vector<Triangle>& triangles);
  // Barycentrics of p in triangle `tri`; true when p lies inside it.
  bool inside(int tri, Vec2 p, TriangleHit* hit) const {
    const Affine& t = aff_[tri];
    Vec2 d = p - t.a;
    double b1 = d.x * t.u.x + d.y * t.u.y, b2 = d.x * t.v.x + d.y * t.v.y, b0 = 1 - b1 - b2;
    *hit = TriangleHit{tri, b0, b1, b2};
    return b0 >= -1e-9 && b1 >= -1e-9 && b2 >= -1e-9;
  }
  std::optional<TriangleHit> locate(Vec2 p) const {
    if (!(p.x >= lo_.x && p.y >= lo_.y && p.x <= hi_.x && p.y <= hi_.y) || nx_ == 0) return std::nullopt;
    int cx = std::min(static_cast<int>((p.x - lo_.x) * inv_x_), nx_ - 1);
    int cy = std::min(static_cast<int>((p.y - lo_.y) * inv_y_), ny_ - 1);
    size_t cell = static_cast<size_t>(cy) * nx_ + cx;
    const float px = static_cast<float>(p.x - lo_.x), py = static_cast<float>(p.y - lo_.y);
    for (int k = start_[cell], end = start_[cell + 1]; k < end; ++k) {
      const Entry& t = cells_[k];
      float dx = px - t.ax, dy = py - t.ay;
      float b1 = dx * t.ux + dy * t.uy, b2 = dx * t.vx + dy * t.vy, b0 = 1 - b1 - b2;
      if (b0 >= -kTol && b1 >= -kTol && b2 >= -kTol) return TriangleHit{t.id, b0, b1, b2};
    }
    // Not found in float: decide in double (the exact test of inside()), so the float shortcut can
    // never lose a point that lies in a triangle, whatever the extent.
    TriangleHit hit;
    for (int k = start_[cell], end = start_[cell + 1]; k < end; ++k)
      if (inside(cells_[k].id, p, &hit)) return hit;
    return std::nullopt;
  }

 private:
  struct Affine {
    Vec2 a, u, v;  // b1 = dot(p - a, u), b2 = dot(p - a, v)
  };
  std::vector<Affine> aff_;
  // Per cell, copies of its triangles' affine maps in float, relative to lo_ (no indirection through
  // a triangle id in the hot loop, and two candidates per cache line: the loads of these entries
  // were the query's cache misses). Float keeps barycentrics to about 1e-6 of a triangle: a point on
  // a shared edge is inside both within kTol, so the grid stays watertight.
  struct alignas(32) Entry {
    float ax, ay, ux, uy, vx, vy;
    int id;
  };
  static constexpr float kTol = 1e-5f;
  Vec2 lo_, hi_;
  int nx_ = 0, ny_ = 0;
  double inv_x_ = 0, inv_y_ = 0;
  std::vector<int> start_;
  std::vector<Entry> cells_;
};

}  // namespace pf
