#pragma once
// The direct part of the non-uniform field (paper 3.1.2-3.1.3): clusters of direct rays, each on its
// own virtual plane parallel to the capture plane (lifted by `height` along its normal), holding
// representative points (Delaunay-triangulated) with one directional sample per probe: the radiance
// probe j measured along the ray from probe j to the point (zero when its view was blocked, so real
// shadows survive interpolation).
//
// Resampling (x, w): for each cluster, the line x + t w (t > 0) meets its plane at q; the triangle
// holding q is located; each vertex v gives its value toward x by interpolating its per-probe samples
// at the point where the line from v through x crosses the capture plane (barycentric over the probe
// triangulation, the nearest probe outside it); the three values are combined barycentrically. The
// nearest cluster (smallest t) with a non-black value wins.
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "capture/capture.h"
#include "core/delaunay.h"
#include "core/nearest_probe_index.h"
#include "core/sampling.h"
#include "direct/occluder_layer.h"
#include "direct/virtual_plane.h"
#include "field/illumination_field.h"
#include "field/probe_fields.h"

namespace pf {

class ByteReader;
class ByteWriter;

struct DirectCluster {
  double height = 0;              // plane offset along the capture-plane normal (capture units); for
                                  // an oriented plane, that of its origin (informative)
  // The cluster's virtual plane: parallel to the capture plane at `height` unless `oriented` (an
  // extended emitter with a fitted normal). points are in this plane's own 2-D frame.
  VirtualPlane frame;
  bool oriented = false;
  Vec3 position;                  // area centroid of the hull polygon of its ray intersections on its plane
  double hull_area = 0;           // area of that polygon (units^2)
  std::vector<Vec3> extent;       // the hull polygon, world coordinates (counter-clockwise in the frame)
  Rgb power;                      // mean over probes of sum L * solid angle of its direct pixels
  int64_t rays = 0;               // direct pixels
  int probes_seeing = 0;          // probes with at least one of its pixels
  std::vector<Vec2> points;       // representative points, coordinates in `frame`
  std::vector<Rgb> samples;       // points.size() x probe count, row = point
};

class DirectLight {
 public:
  DirectLight() = default;
  // probe_xy: the probes' capture-plane coordinates, in the order of the samples' columns.
  DirectLight(CapturePlane plane, std::vector<Vec2> probe_xy, std::vector<DirectCluster> clusters);

  // Radiance of the direct part along (x, w); *t_hit (optional) receives the distance to the winning
  // cluster's plane (infinity when none).
  Rgb Li(const Vec3& x, const Vec3& w, double* t_hit = nullptr) const;
  // Chooses a cluster by power, a triangle by power, a uniform point in it.
  std::optional<LightSample> Sample(const Vec3& x, Vec2 u) const;
  double Pdf(const Vec3& x, const Vec3& w) const;

  bool empty() const { return clusters_.empty(); }
  const std::vector<DirectCluster>& clusters() const { return clusters_; }
  const CapturePlane& plane() const { return plane_; }
  size_t probe_count() const { return probe_xy_.size(); }
  const std::vector<Vec2>& probe_xy() const { return probe_xy_; }
  // Issue 12: the occluders between the capture plane and the clusters. With them, Li multiplies
  // the winning cluster's value by the transmittance of the layer where the ray crosses it (the
  // samples are then the unshadowed ones, occluders/occluder_builder.h). Sample and Pdf keep their
  // distribution (exact); Sample's radiance carries the shadow through Li. nullptr: none.
  void set_occluders(std::shared_ptr<const OccluderSet> occluders);
  const OccluderSet* occluders() const { return occluders_.get(); }
  size_t point_count() const;
  // Total power (luminance of the summed cluster powers).
  double total_power() const { return total_power_; }
  // Resampled value of cluster c at plane point q toward x (exposed for decimation and tests).
  Rgb cluster_value(int c, const Vec3& x, const TriangleHit& hit) const;
  std::optional<TriangleHit> locate(int c, Vec2 q) const;

  // version 1 (the old layout, for compatibility tests) holds no frames: parallel planes only.
  void serialize(ByteWriter& w, uint32_t version = 2) const;
  // Self-contained: the plane and the probes' plane coordinates travel with the clusters.
  // expected_probes 0: any count.
  // version: the .pfield version (1: planes parallel to the capture plane, no frames or extents).
  static DirectLight deserialize(ByteReader& r, size_t expected_probes = 0, uint32_t version = 2);

 private:
  void prepare();
  // cluster_value with x given by its plane coordinates xv and height xh (computed once per query).
  Rgb cluster_value_at(int c, Vec2 xv, double xh, const TriangleHit& hit) const;
  // probe_tri: the probe triangle of the previous vertex of the same query (-1: none), updated.
  struct Runtime;
  // Luminance toward x of vertex v of cluster rt (times its colour gives the radiance).
  // xv: x's capture-plane coordinates; tau = height / (height - x's height): the line from the
  // vertex through x crosses the capture plane at v + (xv - v) tau.
  float vertex_lum(const DirectCluster& c, const Runtime& rt, int vertex, Vec2 xv, double tau, int* probe_tri) const;
  // The same for an oriented plane: the vertex's height varies, so does tau (per vertex).
  float probe_interp(const float* row, Vec2 s, int* probe_tri) const;
  Rgb oriented_value(int c, Vec2 xv, double xh, const TriangleHit& hit) const;

  struct Runtime {
    TriangleLocator locator;      // owns the triangles
    Vec2 lo, hi;                  // bounding box of the points (quick reject)
    Distribution1D triangle_dist; // by area x mean sample luminance
    std::vector<double> triangle_area;
    // Hot-loop copy of the samples: one colour per point and one luminance per (point, probe), as
    // in the file (a row of floats is a third of a row of RGB: fewer cache misses per query).
    std::vector<Rgb> colour;
    std::vector<float> lum;
    // Oriented planes: each vertex's capture-plane coordinates and height.
    std::vector<Vec2> vxy;
    std::vector<double> vh;
  };
  CapturePlane plane_;
  std::vector<Vec2> probe_xy_;
  std::vector<DirectCluster> clusters_;
  std::vector<Runtime> rt_;
  std::vector<int> by_height_;    // clusters on planes parallel to the capture plane
  std::vector<int> oriented_;     // the others
  size_t probe_count_ = 0;
  Distribution1D cluster_dist_;
  TriangleLocator probe_tri_;
  NearestProbeIndex probe_index_;
  double total_power_ = 0;
  std::shared_ptr<const OccluderSet> occluders_;
  std::vector<const OccluderLayer*> layer_of_;  // per cluster, nullptr: no layer
  std::vector<Vec2> layer_centroid_;            // per cluster with a layer: its position on the capture plane
  // The layer's transmittance for a ray from x (plane coordinates xq, height xh) that meets cluster
  // ci's plane, dh above x, at q.
  float layer_transmittance(int ci, Vec2 xq, double xh, Vec2 q, double dh) const {
    const OccluderLayer& l = *layer_of_[ci];
    if (!(xh < l.height)) return 1.0f;
    // Toward the shadow's emitter: q pulled to the centroid (docs/occluders.md, "The shadow's emitter").
    const Vec2 c = layer_centroid_[ci];
    const Vec2 e = c + (q - c) * l.emitter_scale;
    const double a = (l.height - xh) / dh;
    return l.at(xq + (e - xq) * a);
  }
};

}  // namespace pf
