#include "core/nearest_probe_index.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

namespace pf {
namespace {

// The grid cell of a coordinate already divided by the cell size, clamped to [0, n) before the cast:
// a query far off the grid (or NaN) would overflow the int (the pfield fuzz target's query at a
// huge distance: undefined behaviour in the cast, 2026-12-21).
int clamped_cell(double v, int n) {
  if (!(v >= 0)) return 0;
  return v >= n - 1 ? n - 1 : static_cast<int>(v);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

NearestProbeIndex::NearestProbeIndex(std::vector<Vec2> points) : pts_(std::move(points)) {
  if (pts_.empty()) return;
  Vec2 hi = pts_[0];
  lo_ = pts_[0];
  for (const auto& p : pts_) {
    lo_ = Vec2(std::min(lo_.x, p.x), std::min(lo_.y, p.y));
    hi = Vec2(std::max(hi.x, p.x), std::max(hi.y, p.y));
  }
  double w = hi.x - lo_.x, h = hi.y - lo_.y;
  double extent = std::max({w, h, 1e-9});
  int n = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(pts_.size()))));
  cell_ = extent / n;
  nx_ = std::max(1, static_cast<int>(w / cell_) + 1);
  ny_ = std::max(1, static_cast<int>(h / cell_) + 1);
  cells_.resize(static_cast<size_t>(nx_) * ny_);
  for (size_t i = 0; i < pts_.size(); ++i)
    cells_[static_cast<size_t>(cell_y(pts_[i].y)) * nx_ + cell_x(pts_[i].x)].push_back(static_cast<int>(i));
}

int NearestProbeIndex::cell_x(double x) const { return clamped_cell(std::floor((x - lo_.x) / cell_), nx_); }
int NearestProbeIndex::cell_y(double y) const { return clamped_cell(std::floor((y - lo_.y) / cell_), ny_); }

template <class Visit>
void NearestProbeIndex::visit_ring(int cx, int cy, int r, Visit visit) const {
  for (int y = std::max(0, cy - r); y <= std::min(ny_ - 1, cy + r); ++y) {
    const bool edge_row = std::abs(y - cy) == r;
    for (int x = std::max(0, cx - r); x <= std::min(nx_ - 1, cx + r); ++x) {
      if (!edge_row && std::abs(x - cx) != r) {
        x = std::max(x, cx + r - 1);  // inside the ring: visited before
        continue;
      }
      for (int i : cells_[static_cast<size_t>(y) * nx_ + x]) visit(i);
    }
  }
}

// Rings 0..r-1 cover the cells [cx-r+1, cx+r-1] x [cy-r+1, cy+r-1]. A point not yet visited lies in
// the grid outside that box, so beyond one of its sides that is inside the grid; q lies inside the
// box on every such side (its cell is clamped to the grid: a query left of the grid has cx = 0, and
// the box's left side is then not inside the grid).
double NearestProbeIndex::unvisited_bound(Vec2 q, int cx, int cy, int r) const {
  double b = kInf;
  if (cx - r + 1 > 0) b = std::min(b, q.x - (lo_.x + (cx - r + 1) * cell_));
  if (cx + r < nx_) b = std::min(b, lo_.x + (cx + r) * cell_ - q.x);
  if (cy - r + 1 > 0) b = std::min(b, q.y - (lo_.y + (cy - r + 1) * cell_));
  if (cy + r < ny_) b = std::min(b, lo_.y + (cy + r) * cell_ - q.y);
  return std::max(b, 0.0);
}

int NearestProbeIndex::nearest(Vec2 q) const {
  if (pts_.size() <= 1) return pts_.empty() ? -1 : 0;
  const int cx = cell_x(q.x), cy = cell_y(q.y);
  double best = kInf;
  int best_i = -1;
  for (int r = 0;; ++r) {
    if (r > 0) {
      const double b = unvisited_bound(q, cx, cy, r);
      if (b == kInf || (best_i >= 0 && b * b > best)) break;
    }
    visit_ring(cx, cy, r, [&](int i) {
      const Vec2 d = pts_[i] - q;
      const double d2 = dot(d, d);
      if (best_i < 0 || d2 < best || (d2 == best && i < best_i)) best = d2, best_i = i;  // inf: d2 overflowed
    });
  }
  return best_i;
}

void NearestProbeIndex::nearest(Vec2 q, size_t k, const std::vector<char>& active,
                                std::vector<std::pair<double, size_t>>* out) const {
  out->clear();
  if (pts_.empty() || k == 0) return;
  const int cx = cell_x(q.x), cy = cell_y(q.y);
  for (int r = 0;; ++r) {
    if (r > 0) {
      const double b = unvisited_bound(q, cx, cy, r);
      if (b == kInf) break;
      if (out->size() >= k) {
        std::nth_element(out->begin(), out->begin() + static_cast<long>(k - 1), out->end());
        if (b * b > (*out)[k - 1].first) break;
      }
    }
    visit_ring(cx, cy, r, [&](int i) {
      if (!active.empty() && !active[i]) return;
      const Vec2 d = pts_[i] - q;
      out->emplace_back(dot(d, d), static_cast<size_t>(i));
    });
  }
  const size_t m = std::min(k, out->size());
  std::partial_sort(out->begin(), out->begin() + static_cast<long>(m), out->end());
  out->resize(m);
}

NearestProbeRaster::NearestProbeRaster(const NearestProbeIndex& index, size_t k, std::vector<char> active, Vec2 lo,
                                       Vec2 hi, double cell)
    : index_(&index), k_(k), active_(std::move(active)), lo_(lo), cell_(cell) {
  if (!(cell > 0) || !(hi.x > lo.x) || !(hi.y > lo.y) || k == 0) return;
  nx_ = static_cast<int>(std::ceil((hi.x - lo.x) / cell)), ny_ = static_cast<int>(std::ceil((hi.y - lo.y) / cell));
  const double rho = cell * std::sqrt(0.5);
  // Rows in parallel, then joined in row order: the same table for any thread count.
  std::vector<std::vector<size_t>> row_ids(ny_), row_count(ny_);
  tbb::parallel_for(0, ny_, [&](int j) {
    std::vector<std::pair<double, size_t>> near;
    for (int i = 0; i < nx_; ++i) {
      const size_t before = row_ids[j].size();
      const Vec2 c(lo.x + (i + 0.5) * cell, lo.y + (j + 0.5) * cell);
      // The k-th distance and, usually in the same query, every point within r of the centre (the
      // 1e-9 margin above the distances' rounding).
      size_t m = 2 * k + 4;
      index.nearest(c, m, active_, &near);
      if (!near.empty()) {
        const double r = std::sqrt(near[std::min(k, near.size()) - 1].first) + 2 * rho;
        const double r2 = r * r * (1 + 1e-9) + 1e-9;
        while (near.size() == m && near.back().first <= r2) index.nearest(c, m *= 2, active_, &near);
        for (const auto& e : near)
          if (e.first <= r2) row_ids[j].push_back(e.second);
      }
      row_count[j].push_back(row_ids[j].size() - before);
    }
  });
  start_.reserve(static_cast<size_t>(nx_) * ny_ + 1);
  for (int j = 0; j < ny_; ++j) {
    size_t at = ids_.size();
    for (size_t n : row_count[j]) start_.push_back(at), at += n;
    ids_.insert(ids_.end(), row_ids[j].begin(), row_ids[j].end());
  }
  start_.push_back(ids_.size());
}

void NearestProbeRaster::nearest(Vec2 q, std::vector<std::pair<double, size_t>>* out) const {
  const double fx = std::floor((q.x - lo_.x) / cell_), fy = std::floor((q.y - lo_.y) / cell_);
  if (!(fx >= 0 && fy >= 0 && fx < nx_ && fy < ny_)) return index_->nearest(q, k_, active_, out);
  const size_t c = static_cast<size_t>(fy) * nx_ + static_cast<size_t>(fx);
  out->clear();
  for (size_t e = start_[c]; e < start_[c + 1]; ++e) {
    const Vec2 d = index_->point(ids_[e]) - q;
    out->emplace_back(dot(d, d), ids_[e]);
  }
  const size_t m = std::min(k_, out->size());
  std::partial_sort(out->begin(), out->begin() + static_cast<long>(m), out->end());
  out->resize(m);
}

}  // namespace pf
