#include "direct/ray_structure.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <tbb/parallel_for.h>

#include "core/delaunay.h"
#include "core/rng.h"
#include "core/sampling.h"

namespace pf {

int PixelLabels::cluster_of(int probe, int pixel) const {
  const auto& v = per_probe[probe];
  auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(pixel, -1));
  return (it != v.end() && it->first == pixel) ? it->second : -1;
}

PixelLabels label_pixels(const Capture& cap, const DirectRays& rays, const std::vector<RayCluster>& clusters) {
  PixelLabels l;
  l.per_probe.resize(cap.probes.size());
  for (size_t c = 0; c < clusters.size(); ++c)
    for (int b : clusters[c].blobs) {
      const auto& blob = rays.blobs[b];
      for (size_t r = blob.first; r < blob.first + blob.count; ++r)
        l.per_probe[blob.probe].push_back({rays.rays[r].pixel, static_cast<int>(c)});
    }
  for (auto& v : l.per_probe) std::sort(v.begin(), v.end());
  return l;
}

std::vector<Vec2> representative_points(const std::vector<Vec2>& q, const std::vector<double>& bright, double radius) {
  std::vector<Vec2> out;
  const size_t n = q.size();
  if (n == 0) return out;
  // Uniform grid of cell = radius: the nearest unassigned intersection within the radius is in the
  // 3x3 cells around the point.
  Vec2 lo = q[0];
  for (auto p : q) lo = Vec2(std::min(lo.x, p.x), std::min(lo.y, p.y));
  double inv = 1.0 / radius, r2 = radius * radius;
  auto key = [&](int64_t cx, int64_t cy) { return (cx << 32) ^ (cy & 0xffffffff); };
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (size_t i = 0; i < n; ++i)
    grid[key(static_cast<int64_t>((q[i].x - lo.x) * inv), static_cast<int64_t>((q[i].y - lo.y) * inv))].push_back(
        static_cast<int>(i));
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return bright[a] > bright[b]; });
  std::vector<char> used(n, 0);
  for (int seed : order) {
    if (used[seed]) continue;
    used[seed] = 1;
    Vec2 sum = q[seed];
    double cnt = 1;
    Vec2 p = q[seed];
    while (true) {
      int64_t cx = static_cast<int64_t>(std::floor((p.x - lo.x) * inv)), cy = static_cast<int64_t>(std::floor((p.y - lo.y) * inv));
      int best = -1;
      double bd = 0;
      for (int64_t dx = -1; dx <= 1; ++dx)
        for (int64_t dy = -1; dy <= 1; ++dy) {
          auto it = grid.find(key(cx + dx, cy + dy));
          if (it == grid.end()) continue;
          // Assigned intersections are compacted out of the cell as it is scanned (a dense cell
          // of a big cluster is scanned many times). The choice, the least (distance, index), does
          // not depend on the scan order.
          auto& cell = it->second;
          size_t keep = 0;
          for (size_t k = 0; k < cell.size(); ++k) {
            int i = cell[k];
            if (used[i]) continue;
            cell[keep++] = i;
            Vec2 d = q[i] - p;
            double d2 = dot(d, d);
            if (d2 <= r2 && (best < 0 || d2 < bd || (d2 == bd && i < best))) bd = d2, best = i;
          }
          cell.resize(keep);
        }
      if (best < 0) break;
      used[best] = 1;
      sum = sum + q[best];
      cnt += 1;
      p = sum * (1.0 / cnt);
    }
    out.push_back(p);
  }
  return out;
}

namespace {
// Value of the structure at q toward probe j over a triangulation (column j of the samples).
bool interpolate(const std::vector<Vec2>& pts, const std::vector<Triangle>& tris, const std::vector<int>& cand,
                 const std::vector<Rgb>& samples, size_t P, Vec2 q, std::vector<float>* out) {
  for (int ti : cand) {
    const auto& t = tris[ti];
    Vec2 a = pts[t[0]], b = pts[t[1]], c = pts[t[2]];
    double d = cross(b - a, c - a);
    if (d == 0) continue;
    double b1 = cross(q - a, c - a) / d, b2 = cross(b - a, q - a) / d, b0 = 1 - b1 - b2;
    if (b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9) continue;
    for (size_t j = 0; j < P; ++j)
      (*out)[j] = static_cast<float>(b0 * luminance(samples[t[0] * P + j]) + b1 * luminance(samples[t[1] * P + j]) +
                                     b2 * luminance(samples[t[2] * P + j]));
    return true;
  }
  return false;
}
}  // namespace

void decimate(std::vector<Vec2>* points, std::vector<Rgb>* samples, size_t P, const StructureOptions& opt) {
  if (P == 0) return;
  for (int pass = 0; pass < opt.max_decimation_passes; ++pass) {
    auto& pts = *points;
    const size_t n = pts.size();
    if (n <= 3) return;
    auto tris = delaunay_triangulate(pts);
    if (tris.empty()) return;
    auto hull = convex_hull_2d(pts);
    std::vector<char> on_hull(n, 0), blocked(n, 0), drop(n, 0);
    for (int h : hull) on_hull[h] = 1;
    std::vector<std::vector<int>> incident(n);
    for (size_t t = 0; t < tris.size(); ++t)
      for (int k = 0; k < 3; ++k) incident[tris[t][k]].push_back(static_cast<int>(t));
    std::vector<double> mean_y(n, 0);
    double ref = 0;
    for (size_t v = 0; v < n; ++v) {
      for (size_t j = 0; j < P; ++j) mean_y[v] += luminance((*samples)[v * P + j]);
      mean_y[v] /= P;
      ref = std::max(ref, mean_y[v]);
    }
    if (!(ref > 0)) ref = 1;
    // Cheapest points first: the least bright are tested before the brightest.
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mean_y[a] < mean_y[b]; });
    // The test of a point reads only this pass's triangulation and samples, never which points were
    // already dropped: the tests of a chunk of the order run in parallel (speculatively, for the
    // points not yet blocked when the chunk starts; blocking only grows within a pass), then the
    // greedy choice walks the chunk in order exactly as one thread would. Same output for any
    // thread count. (The one big cluster of a large capture made this the build's serial tail.)
    std::vector<std::vector<int>> rings(n);
    std::vector<char> ok(n, 0);
    auto test = [&](int v) {
      std::vector<int>& ring = rings[v];
      ring.clear();
      for (int t : incident[v])
        for (int k = 0; k < 3; ++k)
          if (tris[t][k] != v) ring.push_back(tris[t][k]);
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      if (ring.size() < 3) return false;
      std::vector<Vec2> rp;
      for (int r : ring) rp.push_back(pts[r]);
      auto rt = delaunay_triangulate(rp);
      if (rt.empty()) return false;
      std::vector<int> rcand(rt.size());
      std::iota(rcand.begin(), rcand.end(), 0);
      std::vector<Rgb> rs(ring.size() * P);
      for (size_t k = 0; k < ring.size(); ++k)
        std::copy_n(samples->begin() + ring[k] * P, P, rs.begin() + k * P);
      std::vector<double> areas;
      for (int t : incident[v]) {
        Vec2 a = pts[tris[t][0]], b = pts[tris[t][1]], c = pts[tris[t][2]];
        areas.push_back(0.5 * std::abs(cross(b - a, c - a)));
      }
      Distribution1D pick(areas);
      Rng rng(hash_ids(opt.seed, static_cast<uint64_t>(v), static_cast<uint64_t>(pass)), 0x5eed);
      std::vector<float> with(P), without(P);
      double err = 0;
      for (int s = 0; s < opt.decimation_tests && err < opt.decimation_tolerance; ++s) {
        double pm;
        size_t ti = pick.sample_discrete(rng.uniform(), &pm);
        int t = incident[v][ti];
        Vec2 b = sample_uniform_triangle(Vec2(rng.uniform(), rng.uniform()));
        Vec2 q = pts[tris[t][0]] * b.x + pts[tris[t][1]] * b.y + pts[tris[t][2]] * (1 - b.x - b.y);
        std::vector<int> one{t};
        if (!interpolate(pts, tris, one, *samples, P, q, &with)) continue;
        if (!interpolate(rp, rt, rcand, rs, P, q, &without)) {
          err = 1e30;  // the ring without v does not cover q: v is needed
          break;
        }
        for (size_t j = 0; j < P; ++j) err = std::max(err, std::abs(double(with[j]) - without[j]) / ref);
      }
      return err < opt.decimation_tolerance;
    };
    bool changed = false;
    const size_t chunk = 512;
    for (size_t c0 = 0; c0 < n; c0 += chunk) {
      const size_t c1 = std::min(n, c0 + chunk);
      tbb::parallel_for(c0, c1, [&](size_t k) {
        int v = order[k];
        if (on_hull[v] || blocked[v] || incident[v].empty()) return;
        ok[v] = test(v) ? 1 : 0;
      });
      for (size_t k = c0; k < c1; ++k) {
        int v = order[k];
        if (on_hull[v] || blocked[v] || incident[v].empty()) continue;
        const auto& ring = rings[v];
        if (ring.size() < 3) continue;
        bool ring_dropped = false;
        for (int r : ring) ring_dropped |= drop[r] != 0;
        if (ring_dropped) continue;
        if (ok[v]) {
          drop[v] = 1;
          for (int r : ring) blocked[r] = 1;
          changed = true;
        }
      }
    }
    if (!changed) return;
    std::vector<Vec2> np;
    std::vector<Rgb> ns;
    for (size_t v = 0; v < n; ++v) {
      if (drop[v]) continue;
      np.push_back(pts[v]);
      ns.insert(ns.end(), samples->begin() + v * P, samples->begin() + (v + 1) * P);
    }
    *points = std::move(np);
    *samples = std::move(ns);
  }
}

DirectCluster build_cluster_structure(const Capture& cap, const DirectRays& rays, const RayCluster& cl, int ci,
                                      const PixelLabels& labels, const StructureOptions& opt, StructureStats* stats) {
  const auto& pl = cap.plane;
  const size_t P = cap.probes.size();
  DirectCluster out;
  out.height = cl.height;
  out.position = pl.from_plane(cl.centroid, cl.height);
  out.hull_area = cl.hull_area;
  out.power = cl.power_sum * (1.0f / static_cast<float>(P));
  out.rays = cl.rays;
  out.probes_seeing = cl.probes;
  std::vector<Vec2> q;
  std::vector<double> bright, foot;
  for (int b : cl.blobs) {
    const auto& blob = rays.blobs[b];
    const Vec3& o = cap.probes[blob.probe].position;
    double oh = dot(o - pl.origin, pl.normal);
    for (size_t r = blob.first; r < blob.first + blob.count; ++r) {
      const auto& ray = rays.rays[r];
      q.push_back(intersect_at_height(pl, o, ray.dir, cl.height));
      bright.push_back(luminance(ray.L));
      double c = dot(ray.dir, pl.normal);
      foot.push_back(std::sqrt(ray.solid_angle) * (cl.height - oh) / std::pow(c, 1.5));
    }
  }
  std::nth_element(foot.begin(), foot.begin() + foot.size() / 2, foot.end());
  double radius = std::max(1e-9, opt.radius_pixels * foot[foot.size() / 2]);
  std::vector<Vec2> pts = representative_points(q, bright, radius);
  // The hull of the intersections runs through the centres of the outermost pixels: the light's
  // footprint extends half a pixel further, so the support is the hull grown by half a footprint
  // (vertices pushed out along their bisectors). Without it a light one or two pixels wide loses
  // half its power.
  auto hull = convex_hull_2d(q);
  for (int h : hull) pts.push_back(q[h]);
  const double grow = opt.support_growth_pixels * foot[foot.size() / 2];
  if (hull.size() >= 3 && grow > 0) {
    const size_t m = hull.size();
    for (size_t k = 0; k < m; ++k) {
      Vec2 a = q[hull[(k + m - 1) % m]], b = q[hull[k]], c = q[hull[(k + 1) % m]];
      auto out_normal = [](Vec2 u, Vec2 v) {  // CCW polygon: the outward normal of edge u -> v
        Vec2 e = v - u;
        double l = length(e);
        return l > 0 ? Vec2(e.y / l, -e.x / l) : Vec2();
      };
      Vec2 n1 = out_normal(a, b), n2 = out_normal(b, c), mdir = n1 + n2;
      double ml = length(mdir);
      if (!(ml > 0)) continue;
      mdir = mdir * (1.0 / ml);
      double cosh = std::max(0.5, dot(mdir, n1));
      pts.push_back(b + mdir * (grow / cosh));
    }
  } else if (grow > 0) {
    // Fewer than three distinct intersections: a square of the grown size around their mean.
    Vec2 c;
    for (auto p : q) c = c + p;
    c = c * (1.0 / q.size());
    for (auto d : {Vec2(1, 1), Vec2(-1, 1), Vec2(-1, -1), Vec2(1, -1)}) pts.push_back(c + d * grow);
  }
  // Directional samples toward every probe.
  std::vector<Rgb> samples(pts.size() * P);
  // Per probe, a bitmap of this cluster's pixels: points x probes lookups (millions on a large
  // capture) become one bit test instead of a binary search in the probe's labels.
  const size_t npix = static_cast<size_t>(cap.width()) * cap.height();
  std::vector<std::vector<uint64_t>> mine(P);
  tbb::parallel_for(size_t(0), P, [&](size_t j) {
    for (auto [pix, c] : labels.per_probe[j])
      if (c == ci) {
        if (mine[j].empty()) mine[j].assign((npix + 63) / 64, 0);
        mine[j][static_cast<size_t>(pix) >> 6] |= uint64_t(1) << (pix & 63);
      }
  });
  tbb::parallel_for(size_t(0), pts.size(), [&](size_t v) {
    Vec3 p3 = pl.from_plane(pts[v], cl.height);
    for (size_t j = 0; j < P; ++j) {
      const Probe& pr = cap.probes[j];
      Vec3 d = normalize(p3 - pr.position);
      Vec3 dc = pr.rotated ? pr.world_from_camera.transposed() * d : d;
      int pix = static_cast<int>(cap.map.pixel_index(dc));
      if (!mine[j].empty() && (mine[j][static_cast<size_t>(pix) >> 6] >> (pix & 63) & 1))
        samples[v * P + j] = pr.image.pixels[pix];
    }
  });
  if (stats) stats->points_before_decimation = pts.size();
  decimate(&pts, &samples, P, opt);
  if (stats) stats->points_after = pts.size();
  out.points = std::move(pts);
  out.samples = std::move(samples);
  return out;
}

}  // namespace pf
