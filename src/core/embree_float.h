#pragma once
// A coordinate as Embree gets it. Embree builds with denormals flushed to zero, and its
// spatial-split builder asserts (aborts, in Debian's build) when an edge straddles a split plane
// with a zero difference of coordinates: two distinct floats near 1e-37 differ by a subnormal,
// which is zero there. Found by the pfield fuzz target (src/indirect/testdata/
// subnormal_vertices.pfield). Coordinates below 2^-100 go to zero: floats from 2^-100 up are at
// least 2^-123 apart, a normal float. No capture or scene has a coordinate below 1e-30 of its unit
// except zero.
#include <cmath>

namespace pf {

inline float embree_float(double x) {
  const float f = static_cast<float>(x);
  return std::abs(f) < 0x1p-100f ? 0.f : f;
}

}  // namespace pf
