#pragma once
// Delaunay triangulation of directions on the unit sphere, as the convex hull of the unit vectors
// (CGAL, compiled in its own library): the topology of the star-shaped bounding mesh.
#include <array>
#include <span>
#include <vector>

#include "core/vec.h"

namespace pf {

// Triangles (indices into dirs) oriented counter-clockwise seen from outside, in a canonical order.
// Directions that are duplicates (or not extreme) do not appear. Empty when fewer than 4 directions
// span space.
std::vector<std::array<int, 3>> sphere_delaunay(std::span<const Vec3> dirs);

}  // namespace pf
