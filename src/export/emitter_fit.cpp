#include "export/emitter_fit.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "field/nonuniform_field.h"

namespace pf {

Vec3 newell_normal(const std::vector<Vec3>& p) {
  Vec3 n(0, 0, 0);
  for (size_t i = 0; i < p.size(); ++i) n = n + cross(p[i], p[(i + 1) % p.size()]);
  return n;
}

namespace {

struct AreaSample {
  Vec3 point;
  double area;  // the share of the polygon's area it stands for
};

// Stratified points over the polygon's fan triangles: a k x k grid over the unit square folded onto
// each triangle (u + v > 1 reflected), k chosen so every triangle gets samples in proportion to its area.
std::vector<AreaSample> polygon_samples(const std::vector<Vec3>& poly, int samples) {
  std::vector<AreaSample> out;
  double total = 0.5 * length(newell_normal(poly));
  if (poly.size() < 3 || !(total > 0)) return out;
  for (size_t i = 1; i + 1 < poly.size(); ++i) {
    const Vec3 a = poly[0], e1 = poly[i] - a, e2 = poly[i + 1] - a;
    double tri = 0.5 * length(cross(e1, e2));
    if (!(tri > 0)) continue;
    int k = std::max(2, static_cast<int>(std::ceil(std::sqrt(samples * tri / total))));
    for (int y = 0; y < k; ++y)
      for (int x = 0; x < k; ++x) {
        double u = (x + 0.5) / k, v = (y + 0.5) / k;
        if (u + v > 1) u = 1 - u, v = 1 - v;
        out.push_back({a + e1 * u + e2 * v, tri / (k * k)});
      }
  }
  return out;
}

}  // namespace

double seen_weight(const CapturePlane& plane, const OccluderLayer* layer, Vec2 xy, const Vec3& x, const Vec3& p,
                   double area, const Vec3& emit) {
  Vec3 d = p - x;
  double r2 = dot(d, d);
  if (!(r2 > 0)) return 0;
  double cos_s = -dot(d, emit) / std::sqrt(r2);
  if (cos_s <= 0) return 0;  // only the front emits
  double t = 1;
  if (layer) {
    Vec3 w = d / std::sqrt(r2);
    t = layer->along(xy, 0, Vec2(dot(w, plane.e1), dot(w, plane.e2)), dot(w, plane.normal));
  }
  return t * area * cos_s / r2;
}

namespace {

// The cluster's power is what the capture measured of it: the mean over probes of sum L x solid angle
// of its direct pixels. A uniform radiance L over the polygon gives, at the probes, L x the mean solid
// angle G under which they see its front: L = power / G matches the two exactly. (Integrating the
// field's resampled radiance over the polygon instead came out 8-17% low on two_lights: the
// representative points' triangulation covers less than the hull of the pixel footprints.)
// With an occluder layer (issue 12), which the rig carries as shadow-casting geometry, the solid
// angle counts only where the layer lets the light through: the emitter is then as bright as the
// unoccluded light, and the rig's geometry casts the shadows.
Rgb fitted_radiance(const DirectLight& direct, int ci, const std::vector<AreaSample>& pts, const Vec3& emit) {
  const DirectCluster& c = direct.clusters()[ci];
  const CapturePlane& plane = direct.plane();
  const OccluderLayer* layer = direct.occluders() ? direct.occluders()->of_cluster(ci) : nullptr;
  double g = 0;
  for (const Vec2& xy : direct.probe_xy()) {
    const Vec3 x = plane.from_plane(xy);
    for (const AreaSample& s : pts) g += seen_weight(plane, layer, xy, x, s.point, s.area, emit);
  }
  g /= std::max<size_t>(1, direct.probe_xy().size());
  if (!(g > 0)) return Rgb(0.0f);
  return c.power / static_cast<float>(g);
}

}  // namespace

std::vector<Vec3> emitter_polygon(const DirectCluster& c) {
  if (c.extent.size() >= 3) return c.extent;
  double h = 0.5 * std::sqrt(std::max(c.hull_area, 1e-6));
  Vec2 q = c.frame.to_plane(c.position);
  return {c.frame.from_plane({q.x - h, q.y - h}), c.frame.from_plane({q.x + h, q.y - h}),
          c.frame.from_plane({q.x + h, q.y + h}), c.frame.from_plane({q.x - h, q.y + h})};
}

std::vector<RigEmitter> fit_emitters(const DirectLight& direct, int samples) {
  std::vector<RigEmitter> out;
  for (const DirectCluster* c : clusters_by_power(direct)) {
    const int ci = static_cast<int>(c - direct.clusters().data());
    RigEmitter e;
    e.name = fmt::format("light_{:02d}", out.size());
    e.normal = c->frame.normal * -1.0;  // light leaves the plane toward the probes
    e.polygon = emitter_polygon(*c);
    if (dot(newell_normal(e.polygon), e.normal) < 0) std::reverse(e.polygon.begin(), e.polygon.end());
    e.area = 0.5 * length(newell_normal(e.polygon));
    e.oriented = c->oriented;
    e.cluster = ci;
    e.radiance = fitted_radiance(direct, ci, polygon_samples(e.polygon, samples), e.normal);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace pf
