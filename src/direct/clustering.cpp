#include "direct/clustering.h"

#include <Eigen/Dense>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <iterator>
#include <tuple>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <set>

#include "core/delaunay.h"
#include "core/progress.h"
#include "core/union_find.h"
#include "direct/consensus_extent.h"
#include "direct/hull_filter.h"

namespace pf {

Vec2 intersect_at_height(const CapturePlane& pl, const Vec3& o, const Vec3& d, double h) {
  double oh = dot(o - pl.origin, pl.normal);
  double t = (h - oh) / dot(d, pl.normal);
  return pl.to_plane(o + d * t);
}

double cluster_hull_area(const Capture& cap, const DirectRays& rays, const RayCluster& cl, double h, size_t max_rays) {
  size_t total = static_cast<size_t>(cl.rays);
  size_t stride = std::max<size_t>(1, (total + max_rays - 1) / std::max<size_t>(1, max_rays));
  std::vector<Vec2> pts;
  pts.reserve(total / stride + 8);
  // Every stride-th ray of the cluster (in blob order), visited directly.
  size_t k = 0;
  for (int b : cl.blobs) {
    const auto& blob = rays.blobs[b];
    const Vec3& o = cap.probes[blob.probe].position;
    for (size_t r = blob.first + (stride - k % stride) % stride; r < blob.first + blob.count; r += stride)
      pts.push_back(intersect_at_height(cap.plane, o, rays.rays[r].dir, h));
    k += blob.count;
  }
  if (pts.size() < 3) return 0;
  auto hull = convex_hull_filtered(pts);
  return polygon_area(pts, hull);
}

namespace {
// cluster_hull_area for many heights of one cluster. A ray from a probe at height oh meets the plane
// at height h in q = o + (h - oh) s, s its slope (d.e1, d.e2) / (d.n): one blob's points at any
// height above its probe are its slopes scaled and moved, so a ray strictly inside the hull of its
// blob's slopes (by a margin far above rounding, as in hull_candidates) is strictly inside the
// cluster's hull at every such height. Those rays are left out once; the rest are intersected as
// cluster_hull_area does, and their hull has the same vertices, so the same area to the bit.
class HullAreas {
 public:
  HullAreas(const Capture& cap, const DirectRays& rays, const RayCluster& cl, size_t max_rays)
      : cap_(cap), rays_(rays), cl_(cl), max_rays_(max_rays) {
    const auto& pl = cap.plane;
    const size_t total = static_cast<size_t>(cl.rays);
    const size_t stride = std::max<size_t>(1, (total + max_rays - 1) / std::max<size_t>(1, max_rays));
    size_t k = 0;
    for (int b : cl.blobs) {
      const auto& blob = rays.blobs[b];
      const Vec3& o = cap.probes[blob.probe].position;
      std::vector<size_t> rs;
      std::vector<Vec2> slopes;
      for (size_t r = blob.first + (stride - k % stride) % stride; r < blob.first + blob.count; r += stride) {
        const Vec3& d = rays.rays[r].dir;
        const double dn = dot(d, pl.normal);
        rs.push_back(r);
        slopes.push_back(Vec2(dot(d, pl.e1) / dn, dot(d, pl.e2) / dn));
        if (!(dn > 0)) exact_only_ = true;  // the scaling argument needs rays toward the plane
      }
      k += blob.count;
      points_ += rs.size();
      oh_max_ = std::max(oh_max_, dot(o - pl.origin, pl.normal));
      keep_interior(slopes, &rs);
      for (size_t r : rs) kept_.push_back({&o, r});
    }
  }
  double operator()(double h) const {
    if (exact_only_ || !(h > oh_max_)) return cluster_hull_area(cap_, rays_, cl_, h, max_rays_);
    if (points_ < 3) return 0;
    std::vector<Vec2> pts;
    pts.reserve(kept_.size());
    for (const auto& [o, r] : kept_) pts.push_back(intersect_at_height(cap_.plane, *o, rays_.rays[r].dir, h));
    if (pts.size() < 3) return 0;
    auto hull = convex_hull_filtered(pts);
    return polygon_area(pts, hull);
  }

 private:
  // Drops from rs the rays whose slopes are strictly inside the hull of all of them.
  static void keep_interior(const std::vector<Vec2>& s, std::vector<size_t>* rs) {
    if (s.size() < 16) return;
    const auto ring = convex_hull_filtered(s);
    if (ring.size() < 3) return;
    double ext = 0;
    for (int i : ring) ext = std::max({ext, std::abs(s[i].x - s[ring[0]].x), std::abs(s[i].y - s[ring[0]].y)});
    if (!(ext > 0) || !std::isfinite(ext)) return;
    const double margin = 1e-9 * ext * ext;
    std::vector<size_t> out;
    for (size_t i = 0; i < s.size(); ++i) {
      bool inside = true;
      for (size_t e = 0; e < ring.size() && inside; ++e) {
        const Vec2 a = s[ring[e]], b = s[ring[(e + 1) % ring.size()]];
        inside = cross(b - a, s[i] - a) > margin;
      }
      if (!inside) out.push_back((*rs)[i]);
    }
    rs->swap(out);
  }
  const Capture& cap_;
  const DirectRays& rays_;
  const RayCluster& cl_;
  size_t max_rays_;
  std::vector<std::pair<const Vec3*, size_t>> kept_;  // (probe position, ray) in cluster_hull_area's order
  size_t points_ = 0;                                 // rays cluster_hull_area intersects
  double oh_max_ = -std::numeric_limits<double>::infinity();
  bool exact_only_ = false;
};
}  // namespace

namespace {
// The merge criterion of the agglomeration: the merged cluster's central rays (one per blob: its
// power-weighted mean direction) must meet at one 3-D point, each passing it within its blob's own
// angular extent (RMS angular radius + one pixel) times the cut. A pairwise link only says two rays
// pass near each other somewhere; chains of such links join lights at one height far apart (the
// blob of light A in one probe links to light B's in a neighbour that does not see A). The meeting
// point is the least-squares point of the rays (weights 1 / extent^2); rays that are all parallel
// (a light at infinity) define none and are not checked.
class RayMeeting {
 public:
  RayMeeting(const Capture& cap, const DirectRays& rays) : cap_(cap), rays_(rays) {
    const size_t n = rays.blobs.size();
    dir_.resize(n), extent_.resize(n), A_.resize(n), b_.resize(n), members_.resize(n);
    blob_A_.resize(n), blob_b_.resize(n);
    for (size_t k = 0; k < n; ++k) init(static_cast<int>(k));
  }
  bool consistent(int ra, int rb, double cut) const {
    Eigen::Matrix3d A = A_[ra] + A_[rb];
    Eigen::Vector3d b = b_[ra] + b_[rb];
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    if (!(sv(0) > 0) || sv(2) < 1e-9 * sv(0)) return true;
    Eigen::Vector3d x = svd.solve(b);
    for (int r : {ra, rb})
      for (int k : members_[r]) {
        const auto& pe = cap_.probes[rays_.blobs[k].probe].position;
        Vec3 v = Vec3(x(0), x(1), x(2)) - pe;
        double along = dot(v, dir_[k]), across = length(cross(v, dir_[k]));
        if (!(along > 0) || std::atan2(across, along) > cut * extent_[k]) return false;
      }
    return true;
  }
  // Whether the central rays of `members` and of blob `extra` meet at one point (as consistent()).
  bool explains(const std::vector<int>& members, int extra, double cut) const {
    Eigen::Matrix3d A = blob_A_[extra];
    Eigen::Vector3d b = blob_b_[extra];
    for (int k : members) A += blob_A_[k], b += blob_b_[k];
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    if (!(sv(0) > 0) || sv(2) < 1e-9 * sv(0)) return true;
    const Eigen::Vector3d x = svd.solve(b);
    auto passes = [&](int k) {
      Vec3 v = Vec3(x(0), x(1), x(2)) - cap_.probes[rays_.blobs[k].probe].position;
      double along = dot(v, dir_[k]), across = length(cross(v, dir_[k]));
      return along > 0 && std::atan2(across, along) <= cut * extent_[k];
    };
    if (!passes(extra)) return false;
    for (int k : members)
      if (!passes(k)) return false;
    return true;
  }
  // into: the root that keeps the union (the other's members move there).
  void unite(int ra, int rb, int from) {
    int into = from == ra ? rb : ra;
    A_[into] += A_[from], b_[into] += b_[from];
    members_[into].insert(members_[into].end(), members_[from].begin(), members_[from].end());
    members_[from].clear();
  }

 private:
  void init(int k) {
    const auto& blob = rays_.blobs[k];
    Vec3 s;
    double w = 0, sa = 0;
    for (size_t r = blob.first; r < blob.first + blob.count; ++r) {
      const auto& ray = rays_.rays[r];
      double p = luminance(ray.L) * ray.solid_angle;
      s = s + ray.dir * p, w += p, sa += ray.solid_angle;
    }
    Vec3 d = length(s) > 0 ? normalize(s) : Vec3(0, 0, 1);
    double a2 = 0;
    for (size_t r = blob.first; r < blob.first + blob.count; ++r) {
      const auto& ray = rays_.rays[r];
      double p = luminance(ray.L) * ray.solid_angle, a = std::acos(std::clamp(dot(ray.dir, d), -1.0, 1.0));
      a2 += p * a * a;
    }
    dir_[k] = d;
    extent_[k] = (w > 0 ? std::sqrt(a2 / w) : 0) + std::sqrt(sa / std::max<size_t>(1, blob.count));
    Eigen::Vector3d de(d.x, d.y, d.z);
    const Vec3& p = cap_.probes[blob.probe].position;
    Eigen::Matrix3d M = (Eigen::Matrix3d::Identity() - de * de.transpose()) / (extent_[k] * extent_[k]);
    A_[k] = M, b_[k] = M * Eigen::Vector3d(p.x, p.y, p.z);
    blob_A_[k] = A_[k], blob_b_[k] = b_[k];
    members_[k] = {k};
  }
  const Capture& cap_;
  const DirectRays& rays_;
  std::vector<Vec3> dir_;
  std::vector<double> extent_;
  std::vector<Eigen::Matrix3d> A_, blob_A_;  // per root (sums over its members), per blob
  std::vector<Eigen::Vector3d> b_, blob_b_;
  std::vector<std::vector<int>> members_;
};
}  // namespace

namespace {
// One emitter, one cluster. The agglomeration is greedy: a link between views of two different
// lights whose central rays happen to cross (a probe that sees only light B beside one that sees
// only light A) pairs them before either joins its own light's cluster, leaving a ghost of two
// blobs where nothing emits and each light a few views short; and a light whose views fall in two
// groups of probes with no neighbouring pair between them (a shadow band across the stage) is two
// clusters. So, smallest clusters first, every blob moves to the largest cluster at least as large
// as its own that explains it (its central ray and those of the cluster meet at one point within
// each blob's extent x cut, RayMeeting) and holds no blob of its probe, until nothing moves (a move
// into a cluster at least as large raises the sum of squared sizes, so it ends). Clusters left with
// fewer than min_probes probes go back to the indirect part.
void reassign_blobs(const DirectRays& rays, const RayMeeting& meet, double cut, std::vector<std::vector<int>>* groups) {
  auto& g = *groups;
  auto holds_probe = [&](const std::vector<int>& m, int probe) {
    return std::any_of(m.begin(), m.end(), [&](int k) { return rays.blobs[k].probe == probe; });
  };
  for (bool moved = true; moved;) {
    moved = false;
    std::vector<size_t> order(g.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return g[a].size() < g[b].size(); });
    for (size_t gi : order)
      for (size_t k = 0; k < g[gi].size();) {
        const int blob = g[gi][k];
        int best = -1;
        for (size_t gj = 0; gj < g.size(); ++gj) {
          if (gj == gi || g[gj].size() < g[gi].size() || (best >= 0 && g[gj].size() <= g[best].size())) continue;
          if (!holds_probe(g[gj], rays.blobs[blob].probe) && meet.explains(g[gj], blob, cut)) best = static_cast<int>(gj);
        }
        if (best < 0) {
          ++k;
          continue;
        }
        g[best].push_back(blob);
        g[gi].erase(g[gi].begin() + static_cast<long>(k));
        moved = true;
      }
  }
  for (auto& m : g) std::sort(m.begin(), m.end());
}
}  // namespace

void place_cluster(const Capture& cap, const DirectRays& rays, const ClusterOptions& opt, RayCluster* c) {
  c->frame = VirtualPlane::parallel(cap.plane, c->height);
  c->oriented = false;
  std::optional<PlanePose> pose;
  if (opt.orient_extended) {
    if (median_blob_width(rays, c->blobs) >= opt.pose.extended_pixels) {
      pose = fit_plane_pose(cap, rays, c->blobs, opt.pose);  // resolved: its shape tells its pose
    } else if (opt.pose.tilt_evidence > 0 &&
               footprint_voters(cap, rays, c->blobs, c->frame.origin, cap.plane.normal, opt.pose).size() >= 3) {
      // Not resolved, but enough views to test the parallel plane: extended when a tilted plane
      // explains its footprints clearly better (plane_fit.h, stage 2).
      if (auto p = fit_plane_pose(cap, rays, c->blobs, opt.pose)) {
        const double ev = tilt_evidence(cap, rays, c->blobs, *p, opt.pose);
        spdlog::debug("direct: cluster of {} blobs, median width {:.1f} px: fitted normal {:.1f} deg from the capture "
                      "plane's, parallel-plane spread {:.2f}x the fitted one's ({})",
                      c->blobs.size(), median_blob_width(rays, c->blobs),
                      std::acos(std::clamp(dot(p->normal, cap.plane.normal), -1.0, 1.0)) * 180 / M_PI, ev,
                      ev >= opt.pose.tilt_evidence ? "extended" : "compact");
        if (ev >= opt.pose.tilt_evidence) pose = p;
      }
    }
  }
  if (pose) {
    c->frame = VirtualPlane::through(pose->centre, pose->normal, cap.plane);
    c->oriented = true;
    c->height = dot(pose->centre - cap.plane.origin, cap.plane.normal);
  }
  if (!c->oriented && opt.refine_parallel_height) {
    // The hull-area height leans toward the probes (the hull shrinks with the distance): refined to
    // where the footprint centroids of the probes that see the whole light agree (plane_fit.h,
    // stage 4), when at least three such probes resolve it.
    auto voters = footprint_voters(cap, rays, c->blobs, c->frame.origin, c->frame.normal, opt.pose);
    if (voters.size() >= 3) {
      Vec3 p = fit_plane_offset(cap, rays, voters, c->frame.origin, cap.plane.normal, opt.pose);
      double h = dot(p - cap.plane.origin, cap.plane.normal);
      if (h > 0) c->height = h, c->frame = VirtualPlane::parallel(cap.plane, h);
    }
  }
  set_extent(cap, rays, c);
}

void set_extent(const Capture& cap, const DirectRays& rays, RayCluster* c) {
  std::vector<Footprint> feet(c->blobs.size());
  tbb::parallel_for(size_t(0), c->blobs.size(), [&](size_t k) {
    const auto& blob = rays.blobs[c->blobs[k]];
    const Vec3& o = cap.probes[blob.probe].position;
    std::vector<Vec2> q;
    std::vector<double> foot;
    q.reserve(blob.count), foot.reserve(blob.count);
    for (size_t r = blob.first; r < blob.first + blob.count; ++r) {
      const auto& ray = rays.rays[r];
      double t = c->frame.hit(o, ray.dir);
      if (!(t > 0)) continue;
      q.push_back(c->frame.to_plane(o + ray.dir * t));
      foot.push_back(std::sqrt(ray.solid_angle / dot(ray.dir, c->frame.normal)) * t);
    }
    if (q.empty()) return;
    std::nth_element(foot.begin(), foot.begin() + foot.size() / 2, foot.end());
    feet[k] = grown_footprint(q, 0.5 * foot[foot.size() / 2]);
  });
  ConsensusExtent e = consensus_extent(feet);
  c->hull = std::move(e.hull);
  c->centroid = e.centroid;
  c->hull_area = e.area;
}

ClusteringResult cluster_direct_rays(const Capture& cap, const DirectRays& rays, const ClusterOptions& opt,
                                     bool progress) {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  const auto t_start = Clock::now();
  ClusteringResult out;
  const int nb = static_cast<int>(rays.blobs.size());
  const auto& pl = cap.plane;
  std::vector<std::vector<int>> by_probe(cap.probes.size());
  std::vector<char> usable(nb, 0);
  for (int b = 0; b < nb; ++b) {
    const auto& blob = rays.blobs[b];
    usable[b] = blob.min_cos >= opt.min_cos && luminance(blob.power) > 0;
    if (usable[b]) by_probe[blob.probe].push_back(b);
    else out.rejected_blobs.push_back(b);
  }
  // Neighbouring probe pairs.
  std::set<std::pair<int, int>> edges;
  std::vector<Vec2> pxy;
  std::vector<double> pz;
  for (const auto& p : cap.probes) pxy.push_back(pl.to_plane(p.position)), pz.push_back(dot(p.position - pl.origin, pl.normal));
  auto tris = delaunay_triangulate(pxy);
  if (tris.empty()) {
    for (int i = 0; i < static_cast<int>(pxy.size()); ++i)
      for (int j = i + 1; j < static_cast<int>(pxy.size()); ++j) edges.insert({i, j});
  } else {
    for (const auto& t : tris)
      for (int e = 0; e < 3; ++e) {
        int a = t[e], b = t[(e + 1) % 3];
        edges.insert({std::min(a, b), std::max(a, b)});
      }
  }
  // The bar: one unit per probe pair linked, then per cluster kPlaceUnits per blob for its height
  // search and as many for its pose (both cost about the cluster's rays); a blob no cluster takes
  // counts its share when it is dropped.
  constexpr int64_t kPlaceUnits = 8;
  int64_t usable_blobs = 0;
  for (char u : usable) usable_blobs += u;
  Progress bar("direct: clustering", static_cast<int64_t>(edges.size()) + 2 * kPlaceUnits * usable_blobs, progress);
  double hmin = 0;
  for (double z : pz) hmin = std::max(hmin, z);
  // Footprint scale of the probe layout: heights are searched well above the probes.
  double span = 0;
  for (auto q : pxy) span = std::max(span, length(q));
  double h_floor = hmin + 1e-3 * std::max(span, 1.0);

  UnionFind uf(nb);
  std::vector<std::vector<double>> link_heights(nb);
  // Links between blobs of neighbouring probes: mutual best matches (smallest normalised distance)
  // within the cut. Best matches only: two different lights' rays often pass within their blobs'
  // extent somewhere (the cut alone chains lights together), but a light's own blob in the
  // neighbour probe matches it better.
  struct Link {
    double d = std::numeric_limits<double>::infinity(), h = 0;
    int other = -1;
  };
  auto distance = [&](int i, int j, int a, int b, double* h_out) {
    const auto& A = rays.blobs[a];
    const auto& B = rays.blobs[b];
    // q(h) = P + (h - z) s: the difference of the two intersections is a0 + h dd.
    Vec2 a0 = (pxy[i] - A.slope * pz[i]) - (pxy[j] - B.slope * pz[j]);
    Vec2 dd = A.slope - B.slope;
    double dd2 = dot(dd, dd);
    if (!(dd2 > 0)) return std::numeric_limits<double>::infinity();  // parallel: no finite height
    double h = -dot(a0, dd) / dd2;
    if (!(h > h_floor) || !std::isfinite(h)) return std::numeric_limits<double>::infinity();
    double dist = length(a0 + dd * h);
    double scale = (h - 0.5 * (pz[i] + pz[j])) * (A.slope_radius + B.slope_radius + A.pixel_slope + B.pixel_slope);
    *h_out = h;
    return dist / std::max(scale, 1e-300);
  };
  struct Edge {
    int a, b;
    double d, h;
  };
  std::vector<Edge> links;
  for (const auto& [i, j] : edges) {
    std::vector<Link> best_a(by_probe[i].size()), best_b(by_probe[j].size());
    for (size_t ka = 0; ka < by_probe[i].size(); ++ka)
      for (size_t kb = 0; kb < by_probe[j].size(); ++kb) {
        double h = 0;
        double d = distance(i, j, by_probe[i][ka], by_probe[j][kb], &h);
        if (d < best_a[ka].d) best_a[ka] = {d, h, static_cast<int>(kb)};
        if (d < best_b[kb].d) best_b[kb] = {d, h, static_cast<int>(ka)};
      }
    for (size_t ka = 0; ka < best_a.size(); ++ka) {
      const Link& l = best_a[ka];
      if (l.d <= opt.link_cut && best_b[l.other].other == static_cast<int>(ka))
        links.push_back({by_probe[i][ka], by_probe[j][l.other], l.d, l.h});
    }
    bar.advance();
  }
  const double t_links = since(t_start);
  // Agglomerative single linkage: links in order of distance; two clusters merge only when no probe
  // sees both (a light is one blob per probe). This keeps a blob where two lights merge in one
  // probe's view from bridging their clusters: it joins the nearer one. (A light split in two by an
  // occluder in one view keeps its better-matching piece; the other goes back to indirect.)
  std::sort(links.begin(), links.end(), [](const Edge& x, const Edge& y) {
    return std::tie(x.d, x.a, x.b) < std::tie(y.d, y.a, y.b);
  });
  std::vector<std::vector<int>> probes_of(nb);
  for (int bI = 0; bI < nb; ++bI) probes_of[bI] = {rays.blobs[bI].probe};
  RayMeeting meet(cap, rays);
  for (const auto& l : links) {
    int ra = uf.find(l.a), rb = uf.find(l.b);
    if (ra == rb) {
      link_heights[l.a].push_back(l.h), link_heights[l.b].push_back(l.h);
      continue;
    }
    const auto& pa = probes_of[ra];
    const auto& pb = probes_of[rb];
    std::vector<int> both;
    std::set_intersection(pa.begin(), pa.end(), pb.begin(), pb.end(), std::back_inserter(both));
    if (!both.empty()) continue;
    if (opt.merge_check && !meet.consistent(ra, rb, opt.link_cut)) continue;
    std::vector<int> merged;
    std::merge(pa.begin(), pa.end(), pb.begin(), pb.end(), std::back_inserter(merged));
    uf.unite(ra, rb);
    int r = uf.find(ra);
    meet.unite(ra, rb, r == ra ? rb : ra);
    probes_of[r] = std::move(merged);
    if (r != ra) probes_of[ra].clear();
    if (r != rb) probes_of[rb].clear();
    link_heights[l.a].push_back(l.h), link_heights[l.b].push_back(l.h);
  }
  std::map<int, std::vector<int>> by_root;
  for (int b = 0; b < nb; ++b)
    if (usable[b]) by_root[uf.find(b)].push_back(b);
  std::vector<std::vector<int>> groups;
  for (auto& [root, members] : by_root) groups.push_back(std::move(members));
  const double t_merge = since(t_start) - t_links;
  if (opt.merge_check) reassign_blobs(rays, meet, opt.link_cut, &groups);
  const double t_reassign = since(t_start) - t_links - t_merge;
  std::vector<RayCluster> clusters;
  for (auto& members : groups) {
    if (members.empty()) continue;
    RayCluster c;
    c.blobs = members;
    std::set<int> probes;
    std::vector<double> hs;
    for (int b : members) {
      probes.insert(rays.blobs[b].probe);
      c.rays += static_cast<int64_t>(rays.blobs[b].count);
      c.power_sum += rays.blobs[b].power;
      hs.insert(hs.end(), link_heights[b].begin(), link_heights[b].end());
    }
    c.probes = static_cast<int>(probes.size());
    if (c.probes < opt.min_probes || hs.empty()) {
      out.rejected_blobs.insert(out.rejected_blobs.end(), members.begin(), members.end());
      bar.advance(2 * kPlaceUnits * static_cast<int64_t>(members.size()));
      continue;
    }
    std::nth_element(hs.begin(), hs.begin() + hs.size() / 2, hs.end());
    c.height = hs[hs.size() / 2];
    clusters.push_back(std::move(c));
  }
  // Optimal height per cluster (eq. 2), in parallel: each cluster is independent.
  tbb::parallel_for(size_t(0), clusters.size(), [&](size_t ci) {
    auto& c = clusters[ci];
    const HullAreas area(cap, rays, c, opt.hull_max_rays);
    double h0 = c.height;
    double lo = std::max(h_floor, h0 / 8), hi = std::max(lo * 1.01, h0 * 8);
    int n = std::max(8, opt.height_scan);
    std::vector<double> hs(n), as(n);
    // The scan's heights are independent: evaluated in parallel (the big light of a large capture
    // is one long chain otherwise).
    tbb::parallel_for(0, n, [&](int k) {
      hs[k] = lo * std::pow(hi / lo, static_cast<double>(k) / (n - 1));
      as[k] = area(hs[k]);
    });
    int best = static_cast<int>(std::min_element(as.begin(), as.end()) - as.begin());
    double a = hs[std::max(0, best - 1)], b = hs[std::min(n - 1, best + 1)];
    // Golden-section search on [a, b].
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = area(x1), f2 = area(x2);
    for (int it = 0; it < opt.golden_iterations; ++it) {
      if (f1 <= f2) {
        b = x2, x2 = x1, f2 = f1;
        x1 = b - g * (b - a), f1 = area(x1);
      } else {
        a = x1, x1 = x2, f1 = f2;
        x2 = a + g * (b - a), f2 = area(x2);
      }
    }
    double hg = f1 <= f2 ? x1 : x2, fg = std::min(f1, f2);
    if (as[best] < fg) hg = hs[best], fg = as[best];
    c.height = hg;
    bar.advance(kPlaceUnits * static_cast<int64_t>(c.blobs.size()));
    place_cluster(cap, rays, opt, &c);
    bar.advance(kPlaceUnits * static_cast<int64_t>(c.blobs.size()));
  });
  bar.done();
  spdlog::debug("direct: clustering {:.3f} s: links over {} probe pairs {:.3f} s, merges {:.3f} s, reassignment {:.3f} s, "
                "heights and poses of {} clusters {:.3f} s",
                since(t_start), edges.size(), t_links, t_merge, t_reassign, clusters.size(),
                since(t_start) - t_links - t_merge - t_reassign);
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const RayCluster& a, const RayCluster& b) { return luminance(a.power_sum) > luminance(b.power_sum); });
  out.clusters = std::move(clusters);
  std::sort(out.rejected_blobs.begin(), out.rejected_blobs.end());
  return out;
}

}  // namespace pf
