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

TriangleLocator::TriangleLocator(std::vector<Vec2> points, std::vector<Triangle> triangles)
    : pts_(std::move(points)), tris_(std::move(triangles)) {
  if (tris_.empty()) return;
  lo_ = hi_ = pts_[tris_[0][0]];
  for (const auto& t : tris_)
    for (int v : t) {
      lo_ = Vec2(std::min(lo_.x, pts_[v].x), std::min(lo_.y, pts_[v].y));
      hi_ = Vec2(std::max(hi_.x, pts_[v].x), std::max(hi_.y, pts_[v].y));
    }
  double w = std::max(hi_.x - lo_.x, 1e-12), h = std::max(hi_.y - lo_.y, 1e-12);
  // About two triangles per cell on average.
  double cells = std::max(1.0, tris_.size() / 2.0);
  double aspect = w / h;
  nx_ = std::clamp(static_cast<int>(std::sqrt(cells * aspect)), 1, 4096);
  ny_ = std::clamp(static_cast<int>(cells / nx_), 1, 4096);
  inv_cx_ = nx_ / w;
  inv_cy_ = ny_ / h;
  std::vector<std::vector<int>> buckets(static_cast<size_t>(nx_) * ny_);
  for (size_t t = 0; t < tris_.size(); ++t) {
    Vec2 a = pts_[tris_[t][0]], b = pts_[tris_[t][1]], c = pts_[tris_[t][2]];
    int x0 = std::clamp(static_cast<int>((std::min({a.x, b.x, c.x}) - lo_.x) * inv_cx_), 0, nx_ - 1);
    int x1 = std::clamp(static_cast<int>((std::max({a.x, b.x, c.x}) - lo_.x) * inv_cx_), 0, nx_ - 1);
    int y0 = std::clamp(static_cast<int>((std::min({a.y, b.y, c.y}) - lo_.y) * inv_cy_), 0, ny_ - 1);
    int y1 = std::clamp(static_cast<int>((std::max({a.y, b.y, c.y}) - lo_.y) * inv_cy_), 0, ny_ - 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) buckets[static_cast<size_t>(y) * nx_ + x].push_back(static_cast<int>(t));
  }
  cell_start_.resize(buckets.size() + 1, 0);
  for (size_t i = 0; i < buckets.size(); ++i) cell_start_[i + 1] = cell_start_[i] + static_cast<int>(buckets[i].size());
  cell_tris_.reserve(cell_start_.back());
  for (const auto& b : buckets) cell_tris_.insert(cell_tris_.end(), b.begin(), b.end());
}

std::optional<TriangleHit> TriangleLocator::locate(Vec2 p) const {
  if (tris_.empty()) return std::nullopt;
  const double tol = 1e-9 * std::max(hi_.x - lo_.x, hi_.y - lo_.y);
  if (p.x < lo_.x - tol || p.y < lo_.y - tol || p.x > hi_.x + tol || p.y > hi_.y + tol) return std::nullopt;
  int cx = std::clamp(static_cast<int>((p.x - lo_.x) * inv_cx_), 0, nx_ - 1);
  int cy = std::clamp(static_cast<int>((p.y - lo_.y) * inv_cy_), 0, ny_ - 1);
  size_t cell = static_cast<size_t>(cy) * nx_ + cx;
  for (int k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
    const Triangle& t = tris_[cell_tris_[k]];
    Vec2 a = pts_[t[0]], b = pts_[t[1]], c = pts_[t[2]];
    double area = cross(b - a, c - a);
    if (area == 0) continue;
    double inv = 1.0 / area;
    double w_b = cross(p - a, c - a) * inv;
    double w_c = cross(b - a, p - a) * inv;
    double w_a = 1.0 - w_b - w_c;
    const double e = -1e-9;
    if (w_a >= e && w_b >= e && w_c >= e) return TriangleHit{cell_tris_[k], w_a, w_b, w_c};
  }
  return std::nullopt;
}

}  // namespace pf
