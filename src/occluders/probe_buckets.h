#pragma once
// The k probes nearest a point of the capture plane (the occluder sweeps ask this for every cell of
// every candidate height's grid; over all 169 probes of a 13x13 capture it was the largest share of
// the occluder build). Exactly what a partial sort of all probes by (squared distance, index) gives,
// ties on a regular grid broken by index, from a grid of buckets about one probe spacing wide: rings
// of buckets around the point are searched until the next ring cannot hold anything nearer than
// the k-th found. Hand-written rather than a CGAL k-neighbour search because the order of equal
// distances must be the index order the sweeps were defined with.
#include <cstddef>
#include <utility>
#include <vector>

#include "core/vec.h"

namespace pf {

class ProbeBuckets {
 public:
  ProbeBuckets() = default;
  // bucket: the buckets' side (the probes' median spacing; at least 1/256 of their extent).
  ProbeBuckets(const std::vector<Vec2>& xy, double bucket);
  // out: the (squared distance, index) of the min(k, active) nearest, ascending; active empty: all.
  void nearest(Vec2 s, size_t k, const std::vector<char>& active, std::vector<std::pair<double, size_t>>* out) const;

 private:
  int bx(double x) const;
  int by(double y) const;
  size_t index(int i, int j) const;
  std::vector<Vec2> xy_;
  Vec2 lo_;
  double b_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::vector<size_t>> cells_;
};

}  // namespace pf
