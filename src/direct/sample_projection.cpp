#include "direct/sample_projection.h"

#include <tbb/parallel_for.h>

#include <cmath>

#include "core/delaunay.h"
#include "direct/clustering.h"
#include "field/probe_fields.h"

namespace pf {

void project_samples(const Capture& cap, const PixelLabels& labels, int ci, const VirtualPlane& pl,
                     const std::vector<Vec2>& points, std::vector<Rgb>* samples, int k) {
  const size_t P = cap.probes.size(), V = points.size();
  auto tris = V >= 3 ? delaunay_triangulate(points) : std::vector<Triangle>{};
  if (tris.empty()) {
    samples->assign(V * P, Rgb());  // no support to interpolate over: the cluster gives no light
    return;
  }
  // Every column j is read and rewritten in place by task j alone (no copy of the samples).
  std::vector<Rgb>& col = *samples;
  auto zero_column = [&](size_t j) {
    for (size_t v = 0; v < V; ++v) col[v * P + j] = Rgb();
  };
  std::vector<double> hat(V, 0.0);  // integral of each hat function: a third of its triangles' area
  for (const auto& t : tris) {
    double a = 0.5 * std::abs(cross(points[t[1]] - points[t[0]], points[t[2]] - points[t[0]]));
    for (int v : t) hat[v] += a / 3;
  }
  TriangleLocator locator(points, tris);
  const NearestProbeIndex nearest(points);
  const double inv_k = 1.0 / k;
  // One probe per task: every task writes only its own column of the samples, so the sums (in a
  // fixed pixel and sub-ray order) do not depend on the thread count.
  tbb::parallel_for(size_t(0), P, [&](size_t j) {
    const Probe& pr = cap.probes[j];
    if (!(pl.offset(pr.position) < 0)) return zero_column(j);
    // The probe's power on the plane: sum of L x plane area over its pixels of this cluster (pixel
    // centres suffice for the sum; no location needed).
    double i_true = 0;
    const auto& mine = labels.per_probe[j];
    for (size_t e = 0; e < mine.size(); ++e) {
      const auto [pix, c] = mine[e];
      if (c != ci) continue;
      const int pc = pix % cap.width(), prow = pix / cap.width();
      const Vec3 d = pr.pixel_direction(cap.map, pc, prow);
      double cn = dot(d, pl.normal), t = pl.hit(pr.position, d);
      if (cn > 1e-6 && t > 0) i_true += luminance(labels.radiance[j][e]) * cap.map.pixel_solid_angle(pc, prow) * t * t / cn;
    }
    if (!(i_true > 0)) return zero_column(j);
    double i_point = 0;
    for (size_t v = 0; v < V; ++v) i_point += hat[v] * luminance(col[v * P + j]);
    if (i_point > 0.25 * i_true && i_point < 4 * i_true) {
      float s = static_cast<float>(i_true / i_point);
      for (size_t v = 0; v < V; ++v) col[v * P + j] = col[v * P + j] * s;
      return;
    }
    // The point samples missed the light's shape for this probe: the lumped projection itself.
    std::vector<double> acc(3 * V, 0.0);
    for (size_t e = 0; e < mine.size(); ++e) {
      const auto [pix, c] = mine[e];
      if (c != ci) continue;
      const int pc = pix % cap.width(), prow = pix / cap.width();
      const Rgb L = labels.radiance[j][e];
      for (int sy = 0; sy < k; ++sy)
        for (int sx = 0; sx < k; ++sx) {
          double x = pc + (sx + 0.5) * inv_k, y = prow + (sy + 0.5) * inv_k;
          auto dcam = cap.map.direction(x, y);
          if (!dcam) continue;
          Vec3 d = pr.rotated ? pr.world_from_camera * *dcam : *dcam;
          double cn = dot(d, pl.normal), t = pl.hit(pr.position, d);
          if (!(cn > 1e-6) || !(t > 0)) continue;
          const Vec2 q = pl.to_plane(pr.position + d * t);
          // Plane area of the sub-ray: its solid angle x distance^2 / cos.
          const double area = cap.map.jacobian(x, y) * inv_k * inv_k * t * t / cn;
          auto add = [&](int v, double w) {
            acc[3 * v] += w * L.r, acc[3 * v + 1] += w * L.g, acc[3 * v + 2] += w * L.b;
          };
          if (auto hit = locator.locate(q)) {
            const auto& t = tris[hit->triangle];
            add(t[0], area * hit->b0), add(t[1], area * hit->b1), add(t[2], area * hit->b2);
          } else {
            // Outside the support (a pixel's footprint reaches past the grown hull, e.g. the tall
            // pixels of an equirect probe looking up): the nearest point takes it, so no power is
            // lost, displaced by less than a pixel.
            add(nearest.nearest(q), area);
          }
        }
    }
    for (size_t v = 0; v < V; ++v)
      col[v * P + j] = hat[v] <= 0 ? Rgb()
                                   : Rgb(static_cast<float>(acc[3 * v] / hat[v]), static_cast<float>(acc[3 * v + 1] / hat[v]),
                                         static_cast<float>(acc[3 * v + 2] / hat[v]));
  });
}

}  // namespace pf
