#pragma once
// The small types shared by the triangulation and the point locators.
#include <array>

namespace pf {

using Triangle = std::array<int, 3>;  // indices into the point array, counter-clockwise

struct TriangleHit {
  int triangle = -1;
  double b0 = 0, b1 = 0, b2 = 0;  // barycentrics of the triangle's vertices 0, 1, 2
};

}  // namespace pf
