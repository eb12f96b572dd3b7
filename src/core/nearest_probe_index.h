#pragma once
// The probes nearest a point of the capture plane, exact, from a grid of buckets and a ring search.
// Ties break by index (the order the fields and the occluder sweeps were defined with), which is
// why this is not a CGAL k-neighbour search. One index serves the nearest-probe queries of the
// fields and the direct part (one probe, on their hot paths) and the occluder sweeps (the k nearest
// among the active probes, for every cell of every candidate height).
#include <cstddef>
#include <utility>
#include <vector>

#include "core/vec.h"

namespace pf {

class NearestProbeIndex {
 public:
  NearestProbeIndex() = default;
  explicit NearestProbeIndex(std::vector<Vec2> points);
  // The nearest point's index (-1 when there are none).
  int nearest(Vec2 q) const;
  Vec2 point(size_t i) const { return pts_[i]; }
  // out: the (squared distance, index) of the min(k, active) nearest, ascending by (distance,
  // index); active empty: all points.
  void nearest(Vec2 q, size_t k, const std::vector<char>& active, std::vector<std::pair<double, size_t>>* out) const;

 private:
  // Visits every point of the cells at Chebyshev distance r from cell (cx, cy).
  template <class Visit>
  void visit_ring(int cx, int cy, int r, Visit visit) const;
  // A lower bound on the distance from q to any point not in rings 0..r-1 around its (clamped)
  // cell (cx, cy); infinity when those rings cover the grid.
  double unvisited_bound(Vec2 q, int cx, int cy, int r) const;
  int cell_x(double x) const;
  int cell_y(double y) const;

  std::vector<Vec2> pts_;
  Vec2 lo_;
  double cell_ = 1;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> cells_;
};

// The same answer as NearestProbeIndex::nearest(q, k, active, out), for many queries over one
// rectangle (the shadow points of a sweep's cells at every height). Per cell of a raster, every
// active point within d_k(centre) + 2 rho of the cell's centre (rho: its half-diagonal) is a
// candidate: by the triangle inequality that holds the k nearest of any query in the cell, ties
// included, and a query only sorts its cell's candidates (about k + 3 instead of the index's
// rings). Queries outside the rectangle go to the index, which must outlive the raster.
class NearestProbeRaster {
 public:
  NearestProbeRaster(const NearestProbeIndex& index, size_t k, std::vector<char> active, Vec2 lo, Vec2 hi,
                     double cell);
  void nearest(Vec2 q, std::vector<std::pair<double, size_t>>* out) const;

 private:
  const NearestProbeIndex* index_;
  size_t k_;
  std::vector<char> active_;
  Vec2 lo_;
  double cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<size_t> start_, ids_;  // cell c's candidates: ids_[start_[c] .. start_[c + 1])
};

}  // namespace pf
