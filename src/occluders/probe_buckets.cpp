#include "occluders/probe_buckets.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace pf {

ProbeBuckets::ProbeBuckets(const std::vector<Vec2>& xy, double bucket) : xy_(xy) {
  if (xy.empty()) return;
  Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (Vec2 q : xy) lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
  const double span = std::max(hi.x - lo.x, hi.y - lo.y);
  b_ = bucket > 0 ? std::max(bucket, span / 256) : std::max(span, 1.0);
  lo_ = lo;
  nx_ = 1 + static_cast<int>((hi.x - lo.x) / b_), ny_ = 1 + static_cast<int>((hi.y - lo.y) / b_);
  cells_.resize(static_cast<size_t>(nx_) * ny_);
  for (size_t p = 0; p < xy.size(); ++p) cells_[index(bx(xy[p].x), by(xy[p].y))].push_back(p);
}

void ProbeBuckets::nearest(Vec2 s, size_t k, const std::vector<char>& active,
                           std::vector<std::pair<double, size_t>>* out) const {
  out->clear();
  if (cells_.empty() || k == 0) return;
  const int cx = bx(s.x), cy = by(s.y);
  const int rmax = std::max({std::abs(cx), std::abs(nx_ - 1 - cx), std::abs(cy), std::abs(ny_ - 1 - cy)});
  for (int r = 0; r <= rmax; ++r) {
    // Everything in ring r and beyond is at least r - 1 buckets away from s (inside its own).
    if (r >= 1 && out->size() >= k) {
      std::nth_element(out->begin(), out->begin() + static_cast<long>(k - 1), out->end());
      const double kth = (*out)[k - 1].first, reach = (r - 1) * b_;
      if (reach * reach > kth) break;
    }
    for (int j = std::max(0, cy - r); j <= std::min(ny_ - 1, cy + r); ++j) {
      const bool edge_row = std::abs(j - cy) == r;
      for (int i = std::max(0, cx - r); i <= std::min(nx_ - 1, cx + r); ++i) {
        if (!edge_row && std::abs(i - cx) != r) {
          i = std::max(i, cx + r - 1);  // the ring's inside was searched before
          continue;
        }
        for (size_t p : cells_[index(i, j)]) {
          if (!active.empty() && !active[p]) continue;
          const Vec2 dd = xy_[p] - s;
          out->emplace_back(dot(dd, dd), p);
        }
      }
    }
  }
  const size_t m = std::min(k, out->size());
  std::partial_sort(out->begin(), out->begin() + static_cast<long>(m), out->end());
  out->resize(m);
}

int ProbeBuckets::bx(double x) const { return static_cast<int>(std::floor((x - lo_.x) / b_)); }
int ProbeBuckets::by(double y) const { return static_cast<int>(std::floor((y - lo_.y) / b_)); }
size_t ProbeBuckets::index(int i, int j) const {
  return static_cast<size_t>(std::clamp(j, 0, ny_ - 1)) * nx_ + std::clamp(i, 0, nx_ - 1);
}

}  // namespace pf
