#pragma once
// Ray queries against a triangle mesh through Embree 3 (kept behind a plain header). Copies share one
// immutable scene; queries are thread-safe.
#include <memory>

#include "core/vec.h"
#include "indirect/bounding_mesh.h"

namespace pf {

struct MeshHit {
  double t = 0;
  int triangle = -1;
};

class MeshTracer {
 public:
  MeshTracer() = default;
  explicit MeshTracer(const TriMesh& mesh);
  bool empty() const { return !impl_; }
  // Nearest hit with t in (tnear, tfar).
  bool intersect(const Vec3& o, const Vec3& d, double tnear, double tfar, MeshHit* hit) const;
  bool occluded(const Vec3& o, const Vec3& d, double tnear, double tfar) const;
  // Up to 16 rays at once (an Embree packet): t[i] = hit distance or -1 on a miss, tri[i] the triangle.
  void intersect16(const Vec3* o, const Vec3* d, int n, double* t, int* tri) const;
  // Up to 16 occlusion queries at once, each over (0, tfar[i]): out[i] as occluded() would give it.
  void occluded16(const Vec3* o, const Vec3* d, const double* tfar, int n, bool* out) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace pf
