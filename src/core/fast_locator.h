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
    for (int k = start_[cell], end = start_[cell + 1]; k < end; ++k) {
      const Entry& t = cells_[k];
      Vec2 d = p - t.aff.a;
      double b1 = d.x * t.aff.u.x + d.y * t.aff.u.y, b2 = d.x * t.aff.v.x + d.y * t.aff.v.y, b0 = 1 - b1 - b2;
      const double e = -1e-9;
      if (b0 >= e && b1 >= e && b2 >= e) return TriangleHit{t.id, b0, b1, b2};
    }
    return std::nullopt;
  }

 private:
  struct Affine {
    Vec2 a, u, v;  // b1 = dot(p - a, u), b2 = dot(p - a, v)
  };
  std::vector<Affine> aff_;
  // Per cell, copies of its triangles' affine maps (no indirection through a triangle id in the
  // hot loop: one cache line per candidate instead of two dependent loads).
  struct Entry {
    Affine aff;
    int id;
  };
  Vec2 lo_, hi_;
  int nx_ = 0, ny_ = 0;
  double inv_x_ = 0, inv_y_ = 0;
  std::vector<int> start_;
  std::vector<Entry> cells_;
};

}  // namespace pf
