#include "direct/virtual_plane.h"

#include <algorithm>
#include <cmath>

namespace pf {

VirtualPlane VirtualPlane::parallel(const CapturePlane& c, double height) {
  VirtualPlane p;
  p.origin = c.origin + c.normal * height;
  p.e1 = c.e1, p.e2 = c.e2, p.normal = c.normal;
  return p;
}

VirtualPlane VirtualPlane::through(const Vec3& centre, const Vec3& n, const CapturePlane& c) {
  VirtualPlane p;
  p.origin = centre;
  p.normal = normalize(n);
  // The reference axis least aligned with the normal gives a well-conditioned projection.
  Vec3 ref = std::abs(dot(c.e1, p.normal)) < 0.9 ? c.e1 : c.e2;
  p.e1 = normalize(ref - p.normal * dot(ref, p.normal));
  p.e2 = cross(p.normal, p.e1);
  return p;
}

double VirtualPlane::tilt_degrees(const CapturePlane& c) const {
  return std::acos(std::clamp(dot(normal, c.normal), -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace pf
