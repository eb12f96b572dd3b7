#include <algorithm>
#include <cmath>

#include "core/delaunay.h"

namespace pf {

double polygon_area(std::span<const Vec2> points, std::span<const int> ring) {
  double a = 0;
  for (size_t i = 0; i < ring.size(); ++i) {
    const Vec2& p = points[ring[i]];
    const Vec2& q = points[ring[(i + 1) % ring.size()]];
    a += p.x * q.y - q.x * p.y;
  }
  return std::abs(a) * 0.5;
}

}  // namespace pf
