#pragma once
// The virtual plane of one direct-light cluster: an origin, an orthonormal in-plane frame (e1, e2)
// and a normal pointing away from the probes (light leaves the plane along -normal, toward the
// probes). The paper's planes are parallel to the capture plane (`parallel`); an extended emitter
// standing on a wall or tilted gets a plane through its 3-D centre with a fitted normal (`through`).
// Representative points, Delaunay, decimation and resampling all work in the plane's own 2-D frame.
#include "capture/capture.h"
#include "core/vec.h"

namespace pf {

struct VirtualPlane {
  Vec3 origin, e1{1, 0, 0}, e2{0, 1, 0}, normal{0, 0, 1};

  // The capture plane lifted by `height` along its normal (the paper's virtual plane).
  static VirtualPlane parallel(const CapturePlane& capture, double height);
  // The plane through `centre` with unit `normal`; e1 is the capture plane's e1 (or e2, when e1 is
  // nearly normal to the plane) projected into the plane, so frames are reproducible.
  static VirtualPlane through(const Vec3& centre, const Vec3& normal, const CapturePlane& capture);

  Vec2 to_plane(const Vec3& p) const { return {dot(p - origin, e1), dot(p - origin, e2)}; }
  Vec3 from_plane(const Vec2& q) const { return origin + e1 * q.x + e2 * q.y; }
  // Signed distance of p along the normal (negative on the probes' side).
  double offset(const Vec3& p) const { return dot(p - origin, normal); }
  // Distance t > 0 along the unit direction d from o to the plane, for a ray travelling from the
  // probes' side toward the plane (d . normal > 0); 0 when it does not meet the plane so.
  double hit(const Vec3& o, const Vec3& d) const {
    double dn = dot(d, normal), oh = offset(o);
    if (!(dn > 1e-9) || !(oh < 0)) return 0;
    return -oh / dn;
  }
  // Angle in degrees between this plane's normal and the capture plane's normal.
  double tilt_degrees(const CapturePlane& capture) const;
};

}  // namespace pf
