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

}  // namespace pf
