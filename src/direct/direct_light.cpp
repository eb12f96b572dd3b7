#include "direct/direct_light.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/error.h"
#include "io/pfield.h"

namespace pf {

namespace {
// Barycentrics of p in triangle (a, b, c); false when degenerate.
inline bool barycentric(Vec2 p, Vec2 a, Vec2 b, Vec2 c, double* b0, double* b1, double* b2) {
  double d = cross(b - a, c - a);
  if (d == 0) return false;
  *b1 = cross(p - a, c - a) / d;
  *b2 = cross(b - a, p - a) / d;
  *b0 = 1 - *b1 - *b2;
  return true;
}
constexpr double kEps = 1e-9;
}  // namespace

DirectLight::DirectLight(CapturePlane plane, std::vector<Vec2> probe_xy, std::vector<DirectCluster> clusters)
    : plane_(plane), probe_xy_(std::move(probe_xy)), clusters_(std::move(clusters)) {
  prepare();
}

size_t DirectLight::point_count() const {
  size_t n = 0;
  for (const auto& c : clusters_) n += c.points.size();
  return n;
}

void DirectLight::prepare() {
  const size_t P = probe_xy_.size();
  rt_.clear();
  rt_.resize(clusters_.size());
  std::vector<double> cw(clusters_.size(), 0.0);
  total_power_ = 0;
  for (size_t ci = 0; ci < clusters_.size(); ++ci) {
    auto& c = clusters_[ci];
    auto& r = rt_[ci];
    if (!c.oriented) c.frame = VirtualPlane::parallel(plane_, c.height);
    for (auto p : c.points) {
      Vec3 w = c.frame.from_plane(p);
      r.vxy.push_back(plane_.to_plane(w));
      r.vh.push_back(dot(w - plane_.origin, plane_.normal));
    }
    auto tris = delaunay_triangulate(c.points);
    std::vector<double> mean_y(c.points.size(), 0.0);
    r.colour.resize(c.points.size());
    r.lum.resize(c.points.size() * P);
    for (size_t v = 0; v < c.points.size(); ++v) {
      double s = 0;
      Rgb sum;
      for (size_t j = 0; j < P; ++j) {
        float y = luminance(c.samples[v * P + j]);
        r.lum[v * P + j] = y;
        sum += c.samples[v * P + j];
        s += y;
      }
      float ys = luminance(sum);
      r.colour[v] = ys > 0 ? sum / ys : Rgb(1.0f);  // the colour the file stores (serialize)
      mean_y[v] = P ? s / P : 0;
    }
    std::vector<double> weights;
    for (const auto& t : tris) {
      Vec2 a = c.points[t[0]], b = c.points[t[1]], d = c.points[t[2]];
      double area = 0.5 * std::abs(cross(b - a, d - a));
      r.triangle_area.push_back(area);
      weights.push_back(area * (mean_y[t[0]] + mean_y[t[1]] + mean_y[t[2]]) / 3.0);
    }
    r.lo = Vec2(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
    r.hi = Vec2(-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity());
    for (auto p : c.points) {
      r.lo = Vec2(std::min(r.lo.x, p.x), std::min(r.lo.y, p.y));
      r.hi = Vec2(std::max(r.hi.x, p.x), std::max(r.hi.y, p.y));
    }
    double wsum = std::accumulate(weights.begin(), weights.end(), 0.0);
    if (wsum > 0) r.triangle_dist = Distribution1D(weights);
    r.locator = TriangleLocator(c.points, std::move(tris));
    // Sampling weight of the cluster: its measured power; zero-power clusters are never sampled (and
    // then have no sampled triangles either, so Sample and Pdf stay consistent).
    cw[ci] = wsum > 0 ? std::max<double>(luminance(c.power), 1e-30) : 0.0;
    total_power_ += luminance(c.power);
  }
  if (std::accumulate(cw.begin(), cw.end(), 0.0) > 0) cluster_dist_ = Distribution1D(cw);
  probe_count_ = probe_xy_.size();
  by_height_.clear(), oriented_.clear();
  for (int ci = 0; ci < static_cast<int>(clusters_.size()); ++ci) (clusters_[ci].oriented ? oriented_ : by_height_).push_back(ci);
  std::stable_sort(by_height_.begin(), by_height_.end(),
                   [&](int a, int b) { return clusters_[a].height < clusters_[b].height; });
  // Probe triangulation for the per-vertex interpolation between directional samples.
  probe_tri_ = TriangleLocator(probe_xy_, delaunay_triangulate(probe_xy_));
  probe_index_ = NearestProbeIndex(probe_xy_);
}

void DirectLight::set_occluders(std::shared_ptr<const OccluderSet> occluders) {
  occluders_ = std::move(occluders);
  layer_of_.assign(clusters_.size(), nullptr);
  layer_centroid_.assign(clusters_.size(), Vec2());
  if (!occluders_) return;
  for (const auto& l : occluders_->layers)
    if (l.cluster >= 0 && l.cluster < static_cast<int>(clusters_.size())) {
      layer_of_[l.cluster] = &l;
      layer_centroid_[l.cluster] = plane_.to_plane(clusters_[l.cluster].position);
    }
}

std::optional<TriangleHit> DirectLight::locate(int c, Vec2 q) const {
  const auto& r = rt_[c];
  if (q.x < r.lo.x || q.y < r.lo.y || q.x > r.hi.x || q.y > r.hi.y) return std::nullopt;
  return r.locator.locate(q);
}

// The hot loop of Li (about 10 M queries a second): everything below is inlined and kept in scalar
// doubles. Passing Vec2 by value to an out-of-line vertex_lum made the compiler spill and reload it
// (a store-forwarding stall that cost a sixth of the query). The arithmetic is exactly that of the
// straightforward version (same expressions, same order), so results are bit-identical.
[[gnu::always_inline]] inline float DirectLight::vertex_lum(const DirectCluster& c, const Runtime& rt, int v, Vec2 xv,
                                                            double tau, int* probe_tri) const {
  // Where the line from the vertex through x meets the capture plane: the probes around that
  // point hold the directional samples nearest to the direction vertex -> x.
  const size_t P = probe_count_;
  const Vec2 pv = c.points[v];
  const Vec2 s(pv.x + (xv.x - pv.x) * tau, pv.y + (xv.y - pv.y) * tau);
  const float* row = rt.lum.data() + static_cast<size_t>(v) * P;
  const auto& tris = probe_tri_.triangles();
  // The three vertices of one query usually fall in the same probe triangle: try it first.
  TriangleHit hit;
  bool found = *probe_tri >= 0 && probe_tri_.fast().inside(*probe_tri, s, &hit);
  if (!found) {
    if (auto h = probe_tri_.locate(s)) hit = *h, found = true, *probe_tri = h->triangle;
  }
  if (found) {
    const auto& t = tris[hit.triangle];
    return static_cast<float>(row[t[0]] * hit.b0 + row[t[1]] * hit.b1 + row[t[2]] * hit.b2);
  }
  return row[probe_index_.nearest(s)];
}

Rgb DirectLight::cluster_value(int ci, const Vec3& x, const TriangleHit& hit) const {
  Vec2 xv = plane_.to_plane(x);
  double xh = dot(x - plane_.origin, plane_.normal);
  return clusters_[ci].oriented ? oriented_value(ci, xv, xh, hit) : cluster_value_at(ci, xv, xh, hit);
}

float DirectLight::probe_interp(const float* row, Vec2 s, int* probe_tri) const {
  TriangleHit hit;
  bool found = *probe_tri >= 0 && probe_tri_.fast().inside(*probe_tri, s, &hit);
  if (!found) {
    if (auto h = probe_tri_.locate(s)) hit = *h, found = true, *probe_tri = h->triangle;
  }
  if (!found) return row[probe_index_.nearest(s)];
  const auto& t = probe_tri_.triangles()[hit.triangle];
  return static_cast<float>(row[t[0]] * hit.b0 + row[t[1]] * hit.b1 + row[t[2]] * hit.b2);
}

// An oriented plane's vertices lie at different heights: the line from each vertex through x meets
// the capture plane at its own point. When that line is (nearly) parallel to the capture plane or
// x is not below the vertex, no probe looks along it: the probes around x stand in.
Rgb DirectLight::oriented_value(int ci, Vec2 xv, double xh, const TriangleHit& hit) const {
  const auto& rt = rt_[ci];
  const auto& t = rt.locator.triangles()[hit.triangle];
  const size_t P = probe_count_;
  int cached = -1;
  float y[3];
  for (int k = 0; k < 3; ++k) {
    const int v = t[k];
    const double hv = rt.vh[v], den = hv - xh;
    const double tau = den != 0 ? hv / den : 0;
    Vec2 s = xv;
    if (tau > 0 && tau < 1e3) s = rt.vxy[v] + (xv - rt.vxy[v]) * tau;
    y[k] = probe_interp(rt.lum.data() + static_cast<size_t>(v) * P, s, &cached);
  }
  return rt.colour[t[0]] * static_cast<float>(y[0] * hit.b0) + rt.colour[t[1]] * static_cast<float>(y[1] * hit.b1) +
         rt.colour[t[2]] * static_cast<float>(y[2] * hit.b2);
}

Rgb DirectLight::cluster_value_at(int ci, Vec2 xv, double xh, const TriangleHit& hit) const {
  const auto& c = clusters_[ci];
  const auto& rt = rt_[ci];
  const auto& t = rt.locator.triangles()[hit.triangle];
  // tau > 0 (x lies below the cluster's plane): the same for the three vertices, one division.
  double tau = c.height / (c.height - xh);
  // The three rows of luminances are scattered over the cluster's samples: start fetching them
  // (and the vertices' colours) while the probe triangle is located (prefetches only).
  const size_t P = probe_count_;
  for (int k = 0; k < 3; ++k) {
    const char* row = reinterpret_cast<const char*>(rt.lum.data() + static_cast<size_t>(t[k]) * P);
    for (size_t off = 0; off < P * sizeof(float); off += 64) __builtin_prefetch(row + off);
    __builtin_prefetch(&rt.colour[t[k]]);
  }
  int cached = -1;
  float y0 = vertex_lum(c, rt, t[0], xv, tau, &cached), y1 = vertex_lum(c, rt, t[1], xv, tau, &cached),
        y2 = vertex_lum(c, rt, t[2], xv, tau, &cached);
  return rt.colour[t[0]] * static_cast<float>(y0 * hit.b0) + rt.colour[t[1]] * static_cast<float>(y1 * hit.b1) +
         rt.colour[t[2]] * static_cast<float>(y2 * hit.b2);
}

Rgb DirectLight::Li(const Vec3& x, const Vec3& w, double* t_hit) const {
  double best_t = std::numeric_limits<double>::infinity();
  Rgb best;
  double wn = dot(w, plane_.normal);
  if (wn > kEps && !clusters_.empty()) {
    double xh = dot(x - plane_.origin, plane_.normal);
    Vec2 xq = plane_.to_plane(x);
    Vec2 wq(dot(w, plane_.e1), dot(w, plane_.e2));
    // Clusters by increasing height: along the ray t grows with the height, so the first cluster
    // that gives light is the nearest one.
    for (int ci : by_height_) {
      double dh = clusters_[ci].height - xh;
      if (dh <= 0) continue;  // the samples describe light leaving the plane downwards only
      double t = dh / wn;
      Vec2 q = xq + wq * t;
      auto hit = locate(ci, q);
      if (!hit) continue;
      Rgb v = cluster_value_at(ci, xq, xh, *hit);
      if (v.is_black()) continue;
      // The occluders' shadow: the ray still reaches this cluster's plane (nearer clusters gave no
      // light), so what blocks it is this cluster's layer.
      if (!layer_of_.empty() && layer_of_[ci]) v = v * layer_transmittance(ci, xq, xh, q, dh);
      best = v;
      best_t = t;
      break;
    }
  }
  if (!oriented_.empty()) {
    Vec2 xq = plane_.to_plane(x);
    double xh = dot(x - plane_.origin, plane_.normal);
    for (int ci : oriented_) {
      const auto& f = clusters_[ci].frame;
      double t = f.hit(x, w);
      if (!(t > 0) || !(t < best_t)) continue;
      auto hit = locate(ci, f.to_plane(x + w * t));
      if (!hit) continue;
      Rgb v = oriented_value(ci, xq, xh, *hit);
      if (v.is_black()) continue;
      if (!layer_of_.empty() && layer_of_[ci]) {
        const Vec3 p = x + w * t;
        const double dh = dot(p - plane_.origin, plane_.normal) - xh;
        if (dh > 0) v = v * layer_transmittance(ci, xq, xh, plane_.to_plane(p), dh);
      }
      best = v;
      best_t = t;
    }
  }
  if (t_hit) *t_hit = best_t;
  return best;
}

std::optional<LightSample> DirectLight::Sample(const Vec3& x, Vec2 u) const {
  if (cluster_dist_.size() == 0) return std::nullopt;
  double pdf_c;
  size_t ci;
  double uc = cluster_dist_.sample_continuous(u.x, &pdf_c, &ci);
  double u1 = std::clamp(uc - static_cast<double>(ci), 0.0, 1.0 - 1e-12);
  const auto& r = rt_[ci];
  if (r.triangle_dist.size() == 0) return std::nullopt;
  double pdf_t;
  size_t ti;
  double ut = r.triangle_dist.sample_continuous(u1, &pdf_t, &ti);
  double u2 = std::clamp(ut - static_cast<double>(ti), 0.0, 1.0 - 1e-12);
  const auto& tri = r.locator.triangles()[ti];
  const auto& c = clusters_[ci];
  Vec2 b = sample_uniform_triangle(Vec2(u2, u.y));
  Vec2 q = c.points[tri[0]] * b.x + c.points[tri[1]] * b.y + c.points[tri[2]] * (1 - b.x - b.y);
  Vec3 y = c.oriented ? c.frame.from_plane(q) : plane_.from_plane(q, c.height);
  Vec3 d = y - x;
  double dist = length(d);
  if (!(dist > 0)) return std::nullopt;
  Vec3 w = d / dist;
  if (std::abs(dot(w, c.oriented ? c.frame.normal : plane_.normal)) < kEps) return std::nullopt;
  LightSample s;
  s.w = w;
  s.L = Li(x, w);
  s.pdf = Pdf(x, w);
  if (!(s.pdf > 0)) return std::nullopt;
  return s;
}

double DirectLight::Pdf(const Vec3& x, const Vec3& w) const {
  if (cluster_dist_.size() == 0) return 0;
  double wn = dot(w, plane_.normal);
  double xh = dot(x - plane_.origin, plane_.normal);
  Vec2 xq = plane_.to_plane(x);
  Vec2 wq(dot(w, plane_.e1), dot(w, plane_.e2));
  double pdf = 0;
  for (size_t ci = 0; ci < clusters_.size(); ++ci) {
    double pc = cluster_dist_.pmf(ci);
    if (pc <= 0) continue;
    const auto& cl = clusters_[ci];
    double t = 0, cn = wn;
    std::optional<TriangleHit> hit;
    if (cl.oriented) {
      t = cl.frame.hit(x, w), cn = dot(w, cl.frame.normal);
      if (!(t > 0)) continue;
      hit = locate(static_cast<int>(ci), cl.frame.to_plane(x + w * t));
    } else {
      if (std::abs(wn) < kEps) continue;
      t = (cl.height - xh) / wn;
      if (t <= 0) continue;
      hit = locate(static_cast<int>(ci), xq + wq * t);
    }
    if (!hit) continue;
    const auto& r = rt_[ci];
    double area = r.triangle_area[hit->triangle];
    if (area <= 0) continue;
    // Area density on the plane -> solid angle: t^2 / |cos|, with t the distance (w is unit).
    pdf += pc * r.triangle_dist.pmf(hit->triangle) / area * t * t / std::abs(cn);
  }
  return pdf;
}

void DirectLight::serialize(ByteWriter& w, uint32_t version) const {
  const size_t P = probe_xy_.size();
  auto v3 = [&](const Vec3& v) { w.f64(v.x), w.f64(v.y), w.f64(v.z); };
  v3(plane_.origin), v3(plane_.normal), v3(plane_.e1), v3(plane_.e2);
  w.u64(P);
  for (auto q : probe_xy_) w.f64(q.x), w.f64(q.y);
  w.u64(clusters_.size());
  for (const auto& c : clusters_) {
    w.f64(c.height);
    w.f64(c.position.x), w.f64(c.position.y), w.f64(c.position.z);
    w.f64(c.hull_area);
    w.f32(c.power.r), w.f32(c.power.g), w.f32(c.power.b);
    w.u64(static_cast<uint64_t>(c.rays));
    w.u32(static_cast<uint32_t>(c.probes_seeing));
    // Version 2: the plane's frame (the points' coordinates are in it) and the hull polygon.
    if (version >= 2) {
      w.u8(c.oriented ? 1 : 0);
      v3(c.frame.origin), v3(c.frame.e1), v3(c.frame.e2), v3(c.frame.normal);
      w.u64(c.extent.size());
      for (const auto& e : c.extent) v3(e);
    } else if (c.oriented) {
      throw Error("an oriented plane cannot be written in the version 1 layout");
    }
    float scale = 0;
    for (const auto& s : c.samples) scale = std::max(scale, luminance(s));
    if (!(scale > 0)) scale = 1;
    w.f32(scale);
    w.u64(c.points.size());
    for (auto p : c.points) w.f32(static_cast<float>(p.x)), w.f32(static_cast<float>(p.y));
    // Per point one colour (RGB over luminance, from the sum of its samples) and per probe one
    // luminance, as half floats relative to the cluster's brightest sample (11 bits of mantissa, any
    // HDR range): 2 bytes a sample instead of 6. A light's colour does not change with the probe
    // that sees it; what changes (occlusion, falloff) is the luminance.
    const size_t P = probe_xy_.size();
    std::vector<float> ys(P);
    for (size_t v = 0; v < c.points.size(); ++v) {
      Rgb sum;
      for (size_t j = 0; j < P; ++j) sum += c.samples[v * P + j];
      float ysum = luminance(sum);
      Rgb chroma = ysum > 0 ? sum / ysum : Rgb(1.0f);
      w.f16(chroma.r), w.f16(chroma.g), w.f16(chroma.b);
      for (size_t j = 0; j < P; ++j) w.f16(luminance(c.samples[v * P + j]) / scale);
    }
  }
}

namespace {
template <class V3>
void read_frame(ByteReader& r, V3& v3, DirectCluster* c) {
  uint8_t o = r.u8();
  if (o > 1) r.fail("bad plane flag (corrupt)");
  c->oriented = o == 1;
  c->frame.origin = v3(), c->frame.e1 = v3(), c->frame.e2 = v3(), c->frame.normal = v3();
  const auto& f = c->frame;
  if (std::abs(length(f.normal) - 1) > 1e-6 || std::abs(length(f.e1) - 1) > 1e-6 || std::abs(dot(f.e1, f.normal)) > 1e-6)
    r.fail("cluster plane basis is not orthonormal (corrupt)");
  uint64_t n = r.count(24);
  c->extent.resize(n);
  for (auto& e : c->extent) e = v3();
}
}  // namespace

DirectLight DirectLight::deserialize(ByteReader& r, size_t expected_probes, uint32_t version) {
  auto finite = [&](double v, const char* what) {
    if (!std::isfinite(v)) r.fail(std::string("non-finite ") + what + " (corrupt)");
    return v;
  };
  auto v3 = [&]() {
    Vec3 v;
    v.x = finite(r.f64(), "plane"), v.y = finite(r.f64(), "plane"), v.z = finite(r.f64(), "plane");
    return v;
  };
  CapturePlane plane;
  plane.origin = v3(), plane.normal = v3(), plane.e1 = v3(), plane.e2 = v3();
  plane.degenerate = false;
  if (std::abs(length(plane.normal) - 1) > 1e-6 || std::abs(length(plane.e1) - 1) > 1e-6)
    r.fail("capture plane basis is not orthonormal (corrupt)");
  uint64_t P = r.count(16);
  if (expected_probes != 0 && P != expected_probes)
    r.fail("direct part holds samples for " + std::to_string(P) + " probes, the capture has " +
           std::to_string(expected_probes));
  std::vector<Vec2> probe_xy(P);
  for (auto& q : probe_xy) q.x = finite(r.f64(), "probe position"), q.y = finite(r.f64(), "probe position");
  uint64_t n = r.count(8 * 7 + 4 * 3 + 8 + 4 + 4 + 8);
  std::vector<DirectCluster> clusters(n);
  for (auto& c : clusters) {
    c.height = finite(r.f64(), "height");
    c.position.x = finite(r.f64(), "position");
    c.position.y = finite(r.f64(), "position");
    c.position.z = finite(r.f64(), "position");
    c.hull_area = finite(r.f64(), "hull area");
    c.power.r = static_cast<float>(finite(r.f32(), "power"));
    c.power.g = static_cast<float>(finite(r.f32(), "power"));
    c.power.b = static_cast<float>(finite(r.f32(), "power"));
    c.rays = static_cast<int64_t>(r.u64());
    c.probes_seeing = static_cast<int>(r.u32());
    if (version >= 2) read_frame(r, v3, &c);
    float scale = static_cast<float>(finite(r.f32(), "scale"));
    if ((!c.oriented && !(c.height > 0)) || !(scale > 0)) r.fail("cluster with a non-positive height or scale (corrupt)");
    uint64_t np = r.count(8);
    if (np > r.remaining() / (8 + 6 + 2 * P)) r.fail("point count does not fit in the chunk (corrupt)");
    c.points.resize(np);
    for (auto& p : c.points) {
      p.x = finite(r.f32(), "point");
      p.y = finite(r.f32(), "point");
    }
    c.samples.resize(np * P);
    for (uint64_t v = 0; v < np; ++v) {
      Rgb chroma;
      chroma.r = r.f16(), chroma.g = r.f16(), chroma.b = r.f16();
      if (!(chroma.r >= 0 && chroma.g >= 0 && chroma.b >= 0) || !std::isfinite(chroma.max_component()))
        r.fail("bad point colour (corrupt)");
      for (uint64_t j = 0; j < P; ++j) {
        float y = r.f16();
        if (!(y >= 0) || !std::isfinite(y)) r.fail("bad sample (corrupt)");
        c.samples[v * P + j] = chroma * (y * scale);
      }
    }
  }
  if (r.remaining() != 0) r.fail("trailing bytes (corrupt)");
  if (version < 2)
    for (auto& c : clusters) {
      // Version 1: planes parallel to the capture plane; the extent is the points' hull.
      c.frame = VirtualPlane::parallel(plane, c.height);
      for (int h : convex_hull_2d(c.points)) c.extent.push_back(c.frame.from_plane(c.points[h]));
    }
  return DirectLight(plane, std::move(probe_xy), std::move(clusters));
}

}  // namespace pf
