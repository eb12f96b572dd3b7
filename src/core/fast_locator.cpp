#include "core/fast_locator.h"

#include <algorithm>
#include <cmath>

namespace pf {

FastTriangleLocator::FastTriangleLocator(const std::vector<Vec2>& pts, const std::vector<Triangle>& tris) {
  if (tris.empty()) return;
  lo_ = hi_ = pts[tris[0][0]];
  for (const auto& t : tris)
    for (int k : t) {
      lo_ = Vec2(std::min(lo_.x, pts[k].x), std::min(lo_.y, pts[k].y));
      hi_ = Vec2(std::max(hi_.x, pts[k].x), std::max(hi_.y, pts[k].y));
    }
  double w = std::max(hi_.x - lo_.x, 1e-12), h = std::max(hi_.y - lo_.y, 1e-12);
  double cells = std::clamp(4.0 * tris.size(), 1.0, 4.0e6);
  nx_ = std::clamp(static_cast<int>(std::sqrt(cells * w / h)), 1, 4096);
  ny_ = std::clamp(static_cast<int>(cells / nx_), 1, 4096);
  inv_x_ = nx_ / w, inv_y_ = ny_ / h;
  double cw = w / nx_, ch = h / ny_;
  aff_.resize(tris.size());
  std::vector<std::vector<int>> buckets(static_cast<size_t>(nx_) * ny_);
  for (size_t ti = 0; ti < tris.size(); ++ti) {
    Vec2 a = pts[tris[ti][0]], b = pts[tris[ti][1]], c = pts[tris[ti][2]];
    double d = cross(b - a, c - a);
    if (d == 0) {
      aff_[ti] = {a, Vec2(), Vec2()};
      continue;
    }
    // b1 = cross(p - a, c - a) / d, b2 = cross(b - a, p - a) / d.
    Vec2 ca = c - a, ba = b - a;
    aff_[ti] = {a, Vec2(ca.y / d, -ca.x / d), Vec2(-ba.y / d, ba.x / d)};
    const double eps = 1e-9 * std::max(w, h);
    int x0 = std::clamp(static_cast<int>((std::min({a.x, b.x, c.x}) - eps - lo_.x) * inv_x_), 0, nx_ - 1);
    int x1 = std::clamp(static_cast<int>((std::max({a.x, b.x, c.x}) + eps - lo_.x) * inv_x_), 0, nx_ - 1);
    int y0 = std::clamp(static_cast<int>((std::min({a.y, b.y, c.y}) - eps - lo_.y) * inv_y_), 0, ny_ - 1);
    int y1 = std::clamp(static_cast<int>((std::max({a.y, b.y, c.y}) + eps - lo_.y) * inv_y_), 0, ny_ - 1);
    Vec2 v[3] = {a, b, c};
    double orient = d > 0 ? 1 : -1;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        // Separating axis: the cell lies entirely outside one of the triangle's edges.
        Vec2 r0(lo_.x + x * cw - eps, lo_.y + y * ch - eps), r1(r0.x + cw + 2 * eps, r0.y + ch + 2 * eps);
        Vec2 corners[4] = {r0, Vec2(r1.x, r0.y), r1, Vec2(r0.x, r1.y)};
        bool separated = false;
        for (int e = 0; e < 3 && !separated; ++e) {
          Vec2 p = v[e], q = v[(e + 1) % 3];
          bool all_out = true;
          for (const auto& k : corners) all_out &= orient * cross(q - p, k - p) < 0;
          separated = all_out;
        }
        if (!separated) buckets[static_cast<size_t>(y) * nx_ + x].push_back(static_cast<int>(ti));
      }
  }
  start_.assign(buckets.size() + 1, 0);
  for (size_t i = 0; i < buckets.size(); ++i) start_[i + 1] = start_[i] + static_cast<int>(buckets[i].size());
  cells_.reserve(start_.back());
  for (size_t i = 0; i < buckets.size(); ++i) {
    auto& bkt = buckets[i];
    // Test first the triangle that covers most of the cell (estimated on an 8x8 lattice; ties keep
    // the triangle order): most queries then stop at the first candidate.
    if (bkt.size() > 1) {
      const int cx = static_cast<int>(i % nx_), cy = static_cast<int>(i / nx_);
      std::vector<std::pair<int, int>> cover;  // (-covered lattice points, triangle)
      for (int ti : bkt) {
        const Affine& t = aff_[ti];
        int n = 0;
        for (int sy = 0; sy < 8; ++sy)
          for (int sx = 0; sx < 8; ++sx) {
            Vec2 q(lo_.x + (cx + (sx + 0.5) / 8) * cw, lo_.y + (cy + (sy + 0.5) / 8) * ch);
            Vec2 dq = q - t.a;
            double b1 = dq.x * t.u.x + dq.y * t.u.y, b2 = dq.x * t.v.x + dq.y * t.v.y;
            n += b1 >= 0 && b2 >= 0 && b1 + b2 <= 1;
          }
        cover.push_back({-n, ti});
      }
      std::stable_sort(cover.begin(), cover.end(), [](auto a, auto b) { return a.first < b.first; });
      for (size_t k = 0; k < bkt.size(); ++k) bkt[k] = cover[k].second;
    }
    for (int ti : bkt) {
      const Affine& t = aff_[ti];
      cells_.push_back({static_cast<float>(t.a.x - lo_.x), static_cast<float>(t.a.y - lo_.y), static_cast<float>(t.u.x),
                        static_cast<float>(t.u.y), static_cast<float>(t.v.x), static_cast<float>(t.v.y), ti});
    }
  }
}

}  // namespace pf
