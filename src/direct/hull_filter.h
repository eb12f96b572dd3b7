#pragma once
// Convex hull of many points (a large light's million ray intersections): the Akl-Toussaint
// pre-filter drops the points strictly inside the octagon of the 8 extreme points (min/max of x,
// y, x + y, x - y) before core's CGAL hull, which otherwise sorts an index array of all the points
// to map its hull back to indices. Exact: every hull vertex is kept (a point is dropped only when
// it is inside the octagon by a margin far above rounding), so the hull's vertices (as
// coordinates) are those of the unfiltered hull.
#include <span>
#include <vector>

#include "core/vec.h"

namespace pf {

// Indices (ascending) of the points that may be hull vertices.
std::vector<int> hull_candidates(std::span<const Vec2> points);

// convex_hull_2d over the candidates only, as indices into `points` (counter-clockwise).
std::vector<int> convex_hull_filtered(std::span<const Vec2> points);

}  // namespace pf
