#include "direct/ray_structure.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <tuple>
#include <unordered_map>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "core/delaunay.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "direct/hull_filter.h"

namespace pf {

int PixelLabels::cluster_of(int probe, int pixel) const {
  const auto& v = per_probe[probe];
  auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(pixel, -1));
  return (it != v.end() && it->first == pixel) ? it->second : -1;
}

Rgb PixelLabels::radiance_at(int probe, int pixel) const {
  const auto& v = per_probe[probe];
  auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(pixel, -1));
  return radiance[probe][static_cast<size_t>(it - v.begin())];
}

PixelLabels label_pixels(const Capture& cap, const DirectRays& rays, const std::vector<RayCluster>& clusters) {
  // Per probe, (pixel, cluster, ray) sorted by pixel: a pixel is one ray, so the order is the
  // (pixel, cluster) order and each radiance follows its pixel.
  std::vector<std::vector<std::array<size_t, 3>>> entries(cap.probes.size());
  for (size_t c = 0; c < clusters.size(); ++c)
    for (int b : clusters[c].blobs) {
      const auto& blob = rays.blobs[b];
      for (size_t r = blob.first; r < blob.first + blob.count; ++r)
        entries[blob.probe].push_back({static_cast<size_t>(rays.rays[r].pixel), c, r});
    }
  PixelLabels l;
  l.per_probe.resize(cap.probes.size());
  l.radiance.resize(cap.probes.size());
  tbb::parallel_for(size_t(0), entries.size(), [&](size_t j) {
    std::sort(entries[j].begin(), entries[j].end());
    l.per_probe[j].reserve(entries[j].size());
    l.radiance[j].reserve(entries[j].size());
    for (const auto& [pix, c, r] : entries[j]) {
      l.per_probe[j].push_back({static_cast<int>(pix), static_cast<int>(c)});
      l.radiance[j].push_back(rays.rays[r].L);
    }
    std::vector<std::array<size_t, 3>>().swap(entries[j]);
  });
  return l;
}

std::vector<Vec2> representative_points(const std::vector<Vec2>& q, const std::vector<double>& bright, double radius) {
  std::vector<Vec2> out;
  const size_t n = q.size();
  if (n == 0) return out;
  // Uniform grid of cell = radius: the nearest unassigned intersection within the radius is in the
  // 3x3 cells around the point. The cells hold their unassigned intersections contiguously
  // (coordinates copied, struct-of-arrays); an intersection leaves its cell when assigned (the last
  // one of the cell takes its slot), so scans touch only unassigned ones. The choice, the least
  // (distance, index) within the radius, does not depend on the order inside a cell.
  Vec2 lo = q[0], hi = q[0];
  for (auto p : q) lo = Vec2(std::min(lo.x, p.x), std::min(lo.y, p.y)), hi = Vec2(std::max(hi.x, p.x), std::max(hi.y, p.y));
  const double inv = 1.0 / radius, r2 = radius * radius;
  const int64_t nx = static_cast<int64_t>((hi.x - lo.x) * inv) + 1, ny = static_cast<int64_t>((hi.y - lo.y) * inv) + 1;
  auto cx_of = [&](size_t i) { return static_cast<int64_t>((q[i].x - lo.x) * inv); };
  auto cy_of = [&](size_t i) { return static_cast<int64_t>((q[i].y - lo.y) * inv); };
  // Dense cell ids when the grid is not much larger than the point count, else a map of the
  // occupied cells.
  const bool dense = nx > 0 && ny > 0 && static_cast<double>(nx) * static_cast<double>(ny) <= 8.0 * n + (1 << 20);
  std::unordered_map<int64_t, int> sparse;
  auto key = [&](int64_t cx, int64_t cy) { return (cx << 32) ^ (cy & 0xffffffff); };
  std::vector<int> cell_of(n);
  int ncell = 0;
  if (dense) {
    ncell = static_cast<int>(nx * ny);
    for (size_t i = 0; i < n; ++i) cell_of[i] = static_cast<int>(cy_of(i) * nx + cx_of(i));
  } else {
    for (size_t i = 0; i < n; ++i) {
      auto [it, fresh] = sparse.try_emplace(key(cx_of(i), cy_of(i)), ncell);
      if (fresh) ++ncell;
      cell_of[i] = it->second;
    }
  }
  auto cell_at = [&](int64_t cx, int64_t cy) -> int {
    if (dense) return (cx < 0 || cy < 0 || cx >= nx || cy >= ny) ? -1 : static_cast<int>(cy * nx + cx);
    auto it = sparse.find(key(cx, cy));
    return it == sparse.end() ? -1 : it->second;
  };
  std::vector<int> start(ncell + 1, 0), len(ncell, 0);
  for (size_t i = 0; i < n; ++i) ++start[cell_of[i] + 1];
  for (int c = 0; c < ncell; ++c) start[c + 1] += start[c];
  std::vector<double> ex(n), ey(n);
  std::vector<int> eid(n), slot_of(n);
  for (size_t i = 0; i < n; ++i) {
    int c = cell_of[i], s = start[c] + len[c]++;
    ex[s] = q[i].x, ey[s] = q[i].y, eid[s] = static_cast<int>(i), slot_of[i] = s;
  }
  auto remove = [&](int i) {
    int c = cell_of[i], s = slot_of[i], last = start[c] + --len[c];
    if (s != last) {
      ex[s] = ex[last], ey[s] = ey[last], eid[s] = eid[last];
      slot_of[eid[s]] = s;
    }
  };
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  // Brightest first, ties by index (= a stable sort by brightness; a total order, so the parallel
  // sort gives the same order).
  tbb::parallel_sort(order.begin(), order.end(), [&](int a, int b) {
    return bright[a] > bright[b] || (bright[a] == bright[b] && a < b);
  });
  std::vector<char> used(n, 0);
  // A neighbour cell is skipped when its box is farther than the radius (with a margin far above
  // the rounding of the cell assignment): none of its intersections can qualify.
  const double slack = radius * (1 + 1e-6);
  for (int seed : order) {
    if (used[seed]) continue;
    used[seed] = 1;
    remove(seed);
    Vec2 sum = q[seed];
    double cnt = 1;
    Vec2 p = q[seed];
    while (true) {
      const double fx = (p.x - lo.x) * inv, fy = (p.y - lo.y) * inv;
      const int64_t cx = static_cast<int64_t>(std::floor(fx)), cy = static_cast<int64_t>(std::floor(fy));
      // Distances (in cells) from p to its cell's sides.
      const double left = (fx - cx) * radius, right = (cx + 1 - fx) * radius;
      const double below = (fy - cy) * radius, above = (cy + 1 - fy) * radius;
      // best = INT_MAX and bd = inf stand for "none yet"; the update is branch-free (a data-dependent
      // branch per intersection mispredicted about half the time).
      int best = std::numeric_limits<int>::max();
      double bd = std::numeric_limits<double>::infinity();
      for (int64_t dy = -1; dy <= 1; ++dy) {
        const double gy = dy < 0 ? below : dy > 0 ? above : 0;
        if (gy > slack) continue;
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const double gx = dx < 0 ? left : dx > 0 ? right : 0;
          if (gx > slack || gx * gx + gy * gy > slack * slack) continue;
          const int c = cell_at(cx + dx, cy + dy);
          if (c < 0) continue;
          const int s0 = start[c], s1 = s0 + len[c];
          for (int s = s0; s < s1; ++s) {
            const double ddx = ex[s] - p.x, ddy = ey[s] - p.y;
            const double d2 = ddx * ddx + ddy * ddy;
            const int id = eid[s];
            const bool better = (d2 <= r2) & ((d2 < bd) | ((d2 == bd) & (id < best)));
            bd = better ? d2 : bd;
            best = better ? id : best;
          }
        }
      }
      if (best == std::numeric_limits<int>::max()) break;
      used[best] = 1;
      remove(best);
      sum = sum + q[best];
      cnt += 1;
      p = sum * (1.0 / cnt);
    }
    out.push_back(p);
  }
  return out;
}

namespace {
// Value of the structure at q toward probe j over a triangulation (column j of the sample
// luminances, rows = points).
bool interpolate(const std::vector<Vec2>& pts, const std::vector<Triangle>& tris, const std::vector<int>& cand,
                 const float* lum, size_t P, Vec2 q, std::vector<float>* out) {
  for (int ti : cand) {
    const auto& t = tris[ti];
    Vec2 a = pts[t[0]], b = pts[t[1]], c = pts[t[2]];
    double d = cross(b - a, c - a);
    if (d == 0) continue;
    double b1 = cross(q - a, c - a) / d, b2 = cross(b - a, q - a) / d, b0 = 1 - b1 - b2;
    if (b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9) continue;
    const float *y0 = lum + t[0] * P, *y1 = lum + t[1] * P, *y2 = lum + t[2] * P;
    float* o = out->data();
    for (size_t j = 0; j < P; ++j) o[j] = static_cast<float>(b0 * y0[j] + b1 * y1[j] + b2 * y2[j]);
    return true;
  }
  return false;
}
}  // namespace

namespace {
// The decimation over the points' sample luminances (`lum`: points x P floats, row = point,
// compacted in place with the points). Returns the indices (before decimation) of the points kept.
std::vector<int> decimate_luminance(std::vector<Vec2>* points, float* lum, size_t P, const StructureOptions& opt) {
  // Per point, kept in step with the points as they are compacted: a stable id (its index before
  // decimation), its sample luminances (the tests read only luminance), and the memo of its last
  // test: the test is a pure function of the point's id (its random stream), its canonical 1-ring
  // triangles (as stable ids), the samples and the reference luminance, so a point whose
  // neighbourhood did not change since its last test keeps the verdict without re-testing (in the
  // later passes almost every test is such a repeat).
  struct Memo {
    bool valid = false, ok = false;
    double ref = 0;
    std::vector<Triangle> tris;  // canonical, stable ids
  };
  std::vector<int> sid(points->size());
  std::iota(sid.begin(), sid.end(), 0);
  std::vector<Memo> memo(points->size());
  for (int pass = 0; pass < opt.max_decimation_passes; ++pass) {
    auto& pts = *points;
    const size_t n = pts.size();
    if (n <= 3) return sid;
    auto tris = delaunay_triangulate(pts);
    if (tris.empty()) return sid;
    auto hull = convex_hull_filtered(pts);
    std::vector<char> on_hull(n, 0), blocked(n, 0), drop(n, 0);
    // Every point at a hull vertex's coordinates is on the hull: with exact duplicates (a lone
    // intersection's mean is the intersection, which may also be a hull vertex) the hull names one
    // of them and the triangulation keeps one, not necessarily the same.
    std::vector<std::pair<double, double>> hv;
    for (int h : hull) hv.push_back({pts[h].x, pts[h].y});
    std::sort(hv.begin(), hv.end());
    for (size_t v = 0; v < n; ++v)
      on_hull[v] = std::binary_search(hv.begin(), hv.end(), std::make_pair(pts[v].x, pts[v].y)) ? 1 : 0;
    std::vector<std::vector<int>> incident(n);
    for (size_t t = 0; t < tris.size(); ++t)
      for (int k = 0; k < 3; ++k) incident[tris[t][k]].push_back(static_cast<int>(t));
    std::vector<double> mean_y(n, 0);
    tbb::parallel_for(size_t(0), n, [&](size_t v) {
      double m = 0;
      for (size_t j = 0; j < P; ++j) m += lum[v * P + j];
      mean_y[v] = m / P;
    });
    double ref = 0;
    for (size_t v = 0; v < n; ++v) ref = std::max(ref, mean_y[v]);
    if (!(ref > 0)) ref = 1;
    // Cheapest points first: the least bright are tested before the brightest (ties by index, as
    // a stable sort).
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
      // The 1-ring triangles in a canonical form: each rotated to start at its least stable id
      // (keeping the counter-clockwise order), the list sorted; the same neighbourhood gives the
      // same test whatever order the triangulation lists it in.
      std::vector<Triangle> ct;  // current indices, canonical order
      ct.reserve(incident[v].size());
      for (int t : incident[v]) {
        Triangle tr = tris[t];
        int m = 0;
        for (int k = 1; k < 3; ++k)
          if (sid[tr[k]] < sid[tr[m]]) m = k;
        ct.push_back({tr[m], tr[(m + 1) % 3], tr[(m + 2) % 3]});
      }
      std::sort(ct.begin(), ct.end(), [&](const Triangle& x, const Triangle& y) {
        return std::tie(sid[x[0]], sid[x[1]], sid[x[2]]) < std::tie(sid[y[0]], sid[y[1]], sid[y[2]]);
      });
      std::vector<int>& ring = rings[v];
      ring.clear();
      for (const auto& tr : ct)
        for (int k = 0; k < 3; ++k)
          if (tr[k] != v) ring.push_back(tr[k]);
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      if (ring.size() < 3) return false;
      std::vector<Triangle> key(ct.size());
      for (size_t k = 0; k < ct.size(); ++k) key[k] = {sid[ct[k][0]], sid[ct[k][1]], sid[ct[k][2]]};
      Memo& mm = memo[v];
      if (mm.valid && mm.ref == ref && mm.tris == key) return mm.ok;
      std::vector<Vec2> rp;
      for (int r : ring) rp.push_back(pts[r]);
      auto rt = delaunay_triangulate(rp);
      bool result = false;
      if (!rt.empty()) {
        std::vector<int> rcand(rt.size());
        std::iota(rcand.begin(), rcand.end(), 0);
        std::vector<float> rs(ring.size() * P);
        for (size_t k = 0; k < ring.size(); ++k) std::copy_n(lum + ring[k] * P, P, rs.begin() + k * P);
        std::vector<double> areas;
        for (const auto& tr : ct) {
          Vec2 a = pts[tr[0]], b = pts[tr[1]], c = pts[tr[2]];
          areas.push_back(0.5 * std::abs(cross(b - a, c - a)));
        }
        Distribution1D pick(areas);
        Rng rng(hash_ids(opt.seed, static_cast<uint64_t>(sid[v])), 0x5eed);
        std::vector<float> with(P), without(P);
        std::vector<Triangle> one(1);
        const std::vector<int> one_cand{0};
        double err = 0;
        for (int s = 0; s < opt.decimation_tests && err < opt.decimation_tolerance; ++s) {
          double pm;
          size_t ti = pick.sample_discrete(rng.uniform(), &pm);
          one[0] = ct[ti];
          Vec2 b = sample_uniform_triangle(uniform2(rng));
          Vec2 q = pts[one[0][0]] * b.x + pts[one[0][1]] * b.y + pts[one[0][2]] * (1 - b.x - b.y);
          if (!interpolate(pts, one, one_cand, lum, P, q, &with)) continue;
          if (!interpolate(rp, rt, rcand, rs.data(), P, q, &without)) {
            err = 1e30;  // the ring without v does not cover q: v is needed
            break;
          }
          // max_j(|d_j| / ref) = (max_j |d_j|) / ref exactly (rounded division by ref > 0 is
          // monotone): one division per ray instead of one per probe.
          double dmax = 0;
          for (size_t j = 0; j < P; ++j) dmax = std::max(dmax, std::abs(double(with[j]) - without[j]));
          err = std::max(err, dmax / ref);
        }
        result = err < opt.decimation_tolerance;
      }
      mm.valid = true, mm.ok = result, mm.ref = ref, mm.tris = std::move(key);
      return result;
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
    if (!changed) return sid;
    // Compacted in place (a fresh copy of the samples, tens of MB on a large capture, cost more
    // in page faults than the copy itself).
    size_t w = 0;
    for (size_t v = 0; v < n; ++v) {
      if (drop[v]) continue;
      if (w != v) {
        pts[w] = pts[v];
        sid[w] = sid[v];
        memo[w] = std::move(memo[v]);
        std::copy_n(lum + v * P, P, lum + w * P);
      }
      ++w;
    }
    pts.resize(w), sid.resize(w), memo.resize(w);
  }
  return sid;
}
}  // namespace

void decimate(std::vector<Vec2>* points, std::vector<Rgb>* samples, size_t P, const StructureOptions& opt) {
  if (P == 0) return;
  const size_t n = points->size();
  std::vector<float> lum(n * P);
  tbb::parallel_for(size_t(0), n, [&](size_t v) {
    for (size_t j = 0; j < P; ++j) lum[v * P + j] = luminance((*samples)[v * P + j]);
  });
  std::vector<int> kept = decimate_luminance(points, lum.data(), P, opt);
  if (kept.size() == n) return;
  std::vector<Rgb> ns(kept.size() * P);
  for (size_t k = 0; k < kept.size(); ++k) std::copy_n(samples->begin() + kept[k] * P, P, ns.begin() + k * P);
  *samples = std::move(ns);
}


DirectCluster build_cluster_structure(const Capture& cap, const DirectRays& rays, const RayCluster& cl, int ci,
                                      const PixelLabels& labels, const StructureOptions& opt, StructureStats* stats) {
  const VirtualPlane& frame = cl.frame;
  const size_t P = cap.probes.size();
  DirectCluster out;
  out.height = cl.height;
  out.frame = cl.frame;
  out.oriented = cl.oriented;
  out.position = cl.frame.from_plane(cl.centroid);
  out.hull_area = cl.hull_area;
  for (auto h : cl.hull) out.extent.push_back(cl.frame.from_plane(h));
  out.power = cl.power_sum * (1.0f / static_cast<float>(P));
  out.rays = cl.rays;
  out.probes_seeing = cl.probes;
  // The intersections in (blob, ray) order, filled in parallel (a million on a large light).
  std::vector<size_t> first(cl.blobs.size() + 1, 0);
  for (size_t k = 0; k < cl.blobs.size(); ++k) first[k + 1] = first[k] + rays.blobs[cl.blobs[k]].count;
  std::vector<Vec2> q(first.back());
  std::vector<double> bright(first.back()), foot(first.back());
  tbb::parallel_for(size_t(0), cl.blobs.size(), [&](size_t k) {
    const auto& blob = rays.blobs[cl.blobs[k]];
    const Vec3& o = cap.probes[blob.probe].position;
    size_t i = first[k];
    for (size_t r = blob.first; r < blob.first + blob.count; ++r, ++i) {
      const auto& ray = rays.rays[r];
      // Every ray of the cluster meets its plane (clustering checked the probes are in front); a
      // ray that grazes it lands far away and the hull takes it as it is.
      double t = frame.hit(o, ray.dir);
      q[i] = frame.to_plane(o + ray.dir * t);
      bright[i] = luminance(ray.L);
      double c = dot(ray.dir, frame.normal);
      // The pixel's footprint on the plane: sqrt(solid angle x t^2 / cos).
      foot[i] = c > 0 ? std::sqrt(ray.solid_angle / c) * t : 0;
    }
  });
  std::nth_element(foot.begin(), foot.begin() + foot.size() / 2, foot.end());
  double radius = std::max(1e-9, opt.radius_pixels * foot[foot.size() / 2]);
  std::vector<Vec2> pts = representative_points(q, bright, radius);
  // The hull of the intersections runs through the centres of the outermost pixels: the light's
  // footprint extends half a pixel further, so the support is the hull grown by half a footprint
  // (vertices pushed out along their bisectors). Without it a light one or two pixels wide loses
  // half its power.
  auto hull = convex_hull_filtered(q);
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
  // Directional samples toward every probe. The decimation reads only their luminance: gathered
  // here as luminance and pixel index per (point, probe) (uninitialised buffers filled in parallel:
  // on a large capture zero-filling a points x probes colour matrix serially cost more than the
  // lookups), and the colours are read back for the points that survive.
  const size_t V0 = pts.size();
  std::unique_ptr<float[]> lum(new float[V0 * P]);
  std::unique_ptr<int[]> pix_of(new int[V0 * P]);  // -1: no sample (not this cluster's pixel)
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
  // Blocks of points, probe by probe inside a block: nearby points read nearby pixels of one image
  // (point by point, every sample was a cache miss in a different image).
  const size_t block = 256;
  tbb::parallel_for(size_t(0), (V0 + block - 1) / block, [&](size_t bk) {
    const size_t v0 = bk * block, v1 = std::min(V0, v0 + block);
    std::vector<Vec3> p3(v1 - v0);
    for (size_t v = v0; v < v1; ++v) p3[v - v0] = frame.from_plane(pts[v]);
    for (size_t j = 0; j < P; ++j) {
      const Probe& pr = cap.probes[j];
      for (size_t v = v0; v < v1; ++v) {
        int found = -1;
        if (!mine[j].empty()) {
          Vec3 d = normalize(p3[v - v0] - pr.position);
          Vec3 dc = pr.rotated ? pr.world_from_camera.transposed() * d : d;
          int pix = static_cast<int>(cap.map.pixel_index(dc));
          if (mine[j][static_cast<size_t>(pix) >> 6] >> (pix & 63) & 1) found = pix;
        }
        pix_of[v * P + j] = found;
        lum[v * P + j] = found >= 0 ? luminance(labels.radiance_at(static_cast<int>(j), found)) : 0.0f;
      }
    }
  });
  if (stats) stats->points_before_decimation = V0;
  std::vector<int> kept(V0);
  std::iota(kept.begin(), kept.end(), 0);
  if (P > 0) kept = decimate_luminance(&pts, lum.get(), P, opt);
  std::vector<Rgb> samples(kept.size() * P);
  tbb::parallel_for(size_t(0), kept.size(), [&](size_t k) {
    for (size_t j = 0; j < P; ++j) {
      const int pix = pix_of[static_cast<size_t>(kept[k]) * P + j];
      if (pix >= 0) samples[k * P + j] = labels.radiance_at(static_cast<int>(j), pix);
    }
  });
  if (stats) stats->points_after = pts.size();
  out.points = std::move(pts);
  out.samples = std::move(samples);
  return out;
}

}  // namespace pf
