#include "indirect/stereo.h"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>
#include <tuple>

#include "core/progress.h"
#include "core/union_find.h"

namespace pf {
namespace {

struct EpiFeature {
  double psi;     // angle of the epipolar half-plane around the baseline
  double alpha;   // angle from the baseline direction
  int index;
};

// Eight partial sums (the compiler keeps them in vector registers; a single running sum is a
// serial dependency chain it may not reorder): distances are the stereo stage's inner loop.
double desc_dist2(const float* a, const float* b) {
  float s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (int k = 0; k < kDescriptorSize; k += 8)
    for (int j = 0; j < 8; ++j) {
      float d = a[k + j] - b[k + j];
      s[j] += d * d;
    }
  return ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7]));
}

struct Ray {
  Vec3 o, d;
  int probe;
  int feature;  // global feature id
};

bool closest_point(const std::vector<Ray>& rays, Vec3* x) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Ray& r : rays) {
    Eigen::Vector3d d(r.d.x, r.d.y, r.d.z), o(r.o.x, r.o.y, r.o.z);
    Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * o;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  if (es.eigenvalues()(0) < 1e-6 * std::max(1.0, es.eigenvalues()(2))) return false;
  Eigen::Vector3d s = A.ldlt().solve(b);
  *x = Vec3(s(0), s(1), s(2));
  return is_finite(*x);
}

double ray_angle(const Ray& r, const Vec3& x) {
  Vec3 v = x - r.o;
  double l = length(v);
  if (l <= 0) return kPi;
  return std::acos(std::clamp(dot(v / l, r.d), -1.0, 1.0));
}

// Least-squares point of the rays; the worst ray is dropped while any misses it by more than tol (of
// two rays from one probe the worse goes first). False when fewer than min_views rays remain.
bool refine_track(std::vector<Ray>& rays, int min_views, double tol, Vec3* x) {
  while (static_cast<int>(rays.size()) >= min_views) {
    if (!closest_point(rays, x)) return false;
    size_t worst = 0;
    double wa = -1;
    for (size_t k = 0; k < rays.size(); ++k) {
      double a = ray_angle(rays[k], *x);
      if (dot(*x - rays[k].o, rays[k].d) <= 0) a = 2 * kPi;  // behind the probe
      bool dup = false;
      for (size_t m = 0; m < rays.size(); ++m)
        if (m != k && rays[m].probe == rays[k].probe && ray_angle(rays[m], *x) < a) dup = true;
      if (dup) a += 4 * kPi;
      if (a > wa) wa = a, worst = k;
    }
    if (wa <= tol) return true;
    rays.erase(rays.begin() + worst);
  }
  return false;
}

}  // namespace

std::vector<std::pair<int, int>> choose_pairs(const Capture& cap, int max_partners) {
  const int n = static_cast<int>(cap.probes.size());
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < n; ++i) {
    std::vector<int> others;
    for (int j = 0; j < n; ++j)
      if (j != i) others.push_back(j);
    std::stable_sort(others.begin(), others.end(), [&](int a, int b) {
      return length_squared(cap.probes[a].position - cap.probes[i].position) <
             length_squared(cap.probes[b].position - cap.probes[i].position);
    });
    const int m = static_cast<int>(others.size());
    const int k = std::min(m, max_partners);
    for (int t = 0; t < k; ++t) {
      int j = others[m <= max_partners ? t : static_cast<int>((static_cast<long>(t) * (m - 1)) / std::max(1, k - 1))];
      pairs.emplace_back(std::min(i, j), std::max(i, j));
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

std::vector<int> featured_probes(const Capture& cap, int max_probes) {
  const int n = static_cast<int>(cap.probes.size());
  std::vector<int> out;
  if (max_probes <= 0 || n <= max_probes) {
    for (int i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  Vec3 centroid;
  for (const Probe& p : cap.probes) centroid = centroid + p.position / n;
  std::vector<double> d2(n);
  for (int i = 0; i < n; ++i) d2[i] = length_squared(cap.probes[i].position - centroid);
  std::vector<double> nearest(n, INFINITY);  // squared distance to the nearest chosen probe
  int next = static_cast<int>(std::min_element(d2.begin(), d2.end()) - d2.begin());
  for (int k = 0; k < max_probes; ++k) {
    out.push_back(next);
    for (int i = 0; i < n; ++i)
      nearest[i] = std::min(nearest[i], length_squared(cap.probes[i].position - cap.probes[next].position));
    next = static_cast<int>(std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

// A pair's features in one frame around the baseline a -> b: the half-plane angle psi and the angle
// alpha from the baseline, computed once and used by both matching directions (each feature's
// atan2 / acos were a fifth of the stereo stage when every direction computed its own).
struct EpiSet {
  std::vector<EpiFeature> by_index;  // alpha < 0: within the baseline cone, skipped
  std::vector<EpiFeature> sorted;    // usable ones by psi
  std::vector<double> psis;
};

EpiSet epi_set(const ProbeFeatures& f, const Vec3& bh, const Vec3& e1, const Vec3& e2, double cos_max) {
  EpiSet s;
  s.by_index.resize(f.size());
  for (size_t k = 0; k < f.size(); ++k) {
    const Vec3& d = f.dirs[k];
    const double c = dot(d, bh);
    EpiFeature e{0, -1, static_cast<int>(k)};
    if (std::abs(c) <= cos_max) {
      e = EpiFeature{std::atan2(dot(d, e2), dot(d, e1)), std::acos(std::clamp(c, -1.0, 1.0)), static_cast<int>(k)};
      s.sorted.push_back(e);
    }
    s.by_index[k] = e;
  }
  std::sort(s.sorted.begin(), s.sorted.end(), [](const EpiFeature& x, const EpiFeature& y) {
    return std::tie(x.psi, x.index) < std::tie(y.psi, y.index);
  });
  s.psis.resize(s.sorted.size());
  for (size_t k = 0; k < s.sorted.size(); ++k) s.psis[k] = s.sorted[k].psi;
  return s;
}

// Matches of q's features into t's (index into t or -1). The ray of b's feature must be turned
// further from the baseline a -> b than a's ray: q_is_a says which side q is.
std::vector<int> match_directed(const ProbeFeatures& q, const EpiSet& eq, const ProbeFeatures& t, const EpiSet& et,
                                const Vec3& bh, bool q_is_a, double pixel_angle, const MatchOptions& opts) {
  std::vector<int> best(q.size(), -1);
  if (et.sorted.empty()) return best;
  const double tol = opts.epipolar_tol_px * pixel_angle;
  const double min_par = opts.min_parallax_px * pixel_angle;
  const double sin_min = std::sin(opts.min_epipole_angle_deg * kPi / 180);
  // Half-plane angle window: a ray at angle alpha from the baseline that leaves the plane by `tol`
  // turns psi by tol / sin(alpha) <= tol / sin_min.
  const double window = tol / sin_min;
  const double max_d2 = opts.max_descriptor_distance * opts.max_descriptor_distance;
  for (size_t a = 0; a < q.size(); ++a) {
    const EpiFeature& ea = eq.by_index[a];
    if (ea.alpha < 0) continue;
    Vec3 n = normalize(cross(bh, q.dirs[a]));
    double d1 = 1e30, d2 = 1e30;
    int b1 = -1;
    auto scan = [&](double lo, double hi) {
      size_t k = std::lower_bound(et.psis.begin(), et.psis.end(), lo) - et.psis.begin();
      for (; k < et.sorted.size() && et.sorted[k].psi <= hi; ++k) {
        const EpiFeature& e = et.sorted[k];
        if (t.kinds[e.index] != q.kinds[a]) continue;
        const double alpha_a = q_is_a ? ea.alpha : e.alpha, alpha_b = q_is_a ? e.alpha : ea.alpha;
        if (alpha_b < alpha_a + min_par) continue;                // point behind, or rays near-parallel
        if (std::abs(dot(n, t.dirs[e.index])) > tol) continue;     // off the epipolar plane
        double dd = desc_dist2(q.descriptor(a), t.descriptor(e.index));
        if (dd < d1) d2 = d1, d1 = dd, b1 = e.index;
        else if (dd < d2) d2 = dd;
      }
    };
    scan(ea.psi - window, ea.psi + window);
    if (ea.psi - window < -kPi) scan(ea.psi - window + 2 * kPi, kPi);
    if (ea.psi + window > kPi) scan(-kPi, ea.psi + window - 2 * kPi);
    if (b1 < 0 || d1 > max_d2) continue;
    if (d2 < 1e29 && std::sqrt(d1) > opts.ratio * std::sqrt(d2)) continue;
    best[a] = b1;
  }
  return best;
}

}  // namespace

PairMatches match_pair(const ProbeFeatures& fa, const Vec3& pa, const ProbeFeatures& fb, const Vec3& pb,
                       double pixel_angle, const MatchOptions& opts) {
  PairMatches m;
  m.ab.assign(fa.size(), -1), m.ba.assign(fb.size(), -1);
  Vec3 base = pb - pa;
  double blen = length(base);
  if (blen <= 0 || fa.size() == 0 || fb.size() == 0) return m;
  Vec3 bh = base / blen, e1, e2;
  coordinate_system(bh, &e1, &e2);
  const double cos_max = std::cos(opts.min_epipole_angle_deg * kPi / 180);
  EpiSet ea = epi_set(fa, bh, e1, e2, cos_max), eb = epi_set(fb, bh, e1, e2, cos_max);
  m.ab = match_directed(fa, ea, fb, eb, bh, true, pixel_angle, opts);
  m.ba = match_directed(fb, eb, fa, ea, bh, false, pixel_angle, opts);
  return m;
}

StereoPoints triangulate_features(const Capture& cap, const std::vector<ProbeFeatures>& features,
                                  const MatchOptions& opts, bool progress) {
  StereoPoints out;
  const int n = static_cast<int>(cap.probes.size());
  const double px = 2 * kPi / cap.width();
  std::vector<int> offset(n + 1, 0);
  for (int i = 0; i < n; ++i) offset[i + 1] = offset[i] + static_cast<int>(features[i].size());
  out.stats.features = offset[n];
  if (n < 2) return out;

  auto pairs = choose_pairs(cap, opts.max_partners);
  out.stats.pairs = pairs.size();
  struct Match {
    float dist;
    int a, b;
  };
  std::vector<std::vector<Match>> pair_matches(pairs.size());
  Progress match_bar("indirect: stereo pairs", static_cast<int64_t>(pairs.size()), progress);
  tbb::parallel_for(size_t(0), pairs.size(), [&](size_t k) {
    auto [i, j] = pairs[k];
    const Vec3 &pi = cap.probes[i].position, &pj = cap.probes[j].position;
    const PairMatches pm = match_pair(features[i], pi, features[j], pj, px, opts);
    const std::vector<int>&ij = pm.ab, &ji = pm.ba;
    for (size_t a = 0; a < ij.size(); ++a)
      if (ij[a] >= 0 && ji[ij[a]] == static_cast<int>(a)) {  // cross-check
        float d = static_cast<float>(std::sqrt(desc_dist2(features[i].descriptor(a), features[j].descriptor(ij[a]))));
        pair_matches[k].push_back({d, offset[i] + static_cast<int>(a), offset[j] + ij[a]});
      }
    match_bar.advance();
  });
  match_bar.done();
  std::vector<Match> all;
  for (const auto& pm : pair_matches) all.insert(all.end(), pm.begin(), pm.end());
  out.stats.pair_matches = all.size();
  // Tracks: matches joined best first, refusing any join that would put two features of one probe
  // into one track (a wrong match would otherwise chain unrelated points together).
  std::sort(all.begin(), all.end(), [](const Match& x, const Match& y) {
    return std::tie(x.dist, x.a, x.b) < std::tie(y.dist, y.a, y.b);
  });
  std::vector<int> probe_of(offset[n]);
  for (int i = 0; i < n; ++i)
    for (int k = offset[i]; k < offset[i + 1]; ++k) probe_of[k] = i;
  UnionFind uf(offset[n]);
  std::vector<std::vector<int>> probes_in(offset[n]);
  for (int g = 0; g < offset[n]; ++g) probes_in[g] = {probe_of[g]};
  for (const Match& m : all) {
    int ra = uf.find(m.a), rb = uf.find(m.b);
    if (ra == rb) continue;
    const auto &pa = probes_in[ra], &pb = probes_in[rb];
    std::vector<int> merged;
    merged.reserve(pa.size() + pb.size());
    std::set_union(pa.begin(), pa.end(), pb.begin(), pb.end(), std::back_inserter(merged));
    if (merged.size() != pa.size() + pb.size()) continue;  // a probe would appear twice
    uf.unite(ra, rb);
    int r = uf.find(ra);
    probes_in[r] = std::move(merged);
    probes_in[r == ra ? rb : ra].clear();
  }
  // Components with at least min_views members, ordered by their smallest member (the root).
  std::vector<std::vector<int>> comps;
  {
    std::vector<int> comp_of(offset[n], -1);
    for (int g = 0; g < offset[n]; ++g) {
      int r = uf.find(g);
      if (r == g) continue;  // roots are added with their first child below
      if (comp_of[r] < 0) {
        comp_of[r] = static_cast<int>(comps.size());
        comps.push_back({r});
      }
      comps[comp_of[r]].push_back(g);
    }
    std::erase_if(comps, [&](const std::vector<int>& c) { return static_cast<int>(c.size()) < opts.min_views; });
  }
  out.stats.tracks = comps.size();
  const double tol = opts.track_tol_px * px;
  struct TrackResult {
    bool ok = false;
    Vec3 x;
    int views = 0;
    std::vector<double> residuals;
  };
  // Per probe, its features by direction (equirect cells of about the track tolerance), to find the
  // feature a probe has where a point projects: (cell, feature) pairs sorted, not a grid of lists,
  // which held a vector per cell: 58 000 cells a probe at 512 wide, 113 MB over 81 probes, and 16x
  // that at 2048 wide.
  const int GW = std::max(8, static_cast<int>(2 * kPi / std::max(tol, 1e-4))), GH = std::max(4, GW / 2);
  SphereMap grid(Projection::Equirect, GW, GH);
  std::vector<std::vector<std::pair<size_t, int>>> cells(n);
  for (int i = 0; i < n; ++i) {
    cells[i].reserve(features[i].size());
    for (size_t k = 0; k < features[i].size(); ++k)
      cells[i].emplace_back(grid.pixel_index(features[i].dirs[k]), static_cast<int>(k));
    std::sort(cells[i].begin(), cells[i].end());
  }
  auto nearest_feature = [&](int probe, const Vec3& v, FeatureKind kind, const std::vector<int>& track, int* found) {
    Vec2 xy = grid.coordinates(v);
    int cx = static_cast<int>(xy.x), cy = static_cast<int>(xy.y);
    double best = opts.max_descriptor_distance * opts.max_descriptor_distance;
    *found = -1;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        int yy = cy + dy, xx = ((cx + dx) % GW + GW) % GW;
        if (yy < 0 || yy >= GH) continue;
        const size_t cell = size_t(yy) * GW + xx;
        const auto& list = cells[probe];
        for (auto it = std::lower_bound(list.begin(), list.end(), std::make_pair(cell, -1));
             it != list.end() && it->first == cell; ++it) {
          const int k = it->second;
          if (features[probe].kinds[k] != kind) continue;
          if (std::acos(std::clamp(dot(features[probe].dirs[k], v), -1.0, 1.0)) > tol) continue;
          for (int g : track) {
            int p = probe_of[g];
            double dd = desc_dist2(features[probe].descriptor(k), features[p].descriptor(g - offset[p]));
            if (dd < best) best = dd, *found = k;
          }
        }
      }
  };
  std::vector<TrackResult> res(comps.size());
  Progress track_bar("indirect: stereo tracks", static_cast<int64_t>(comps.size()), progress);
  tbb::parallel_for(size_t(0), comps.size(), [&](size_t c) {
    struct Tick {
      Progress& bar;
      ~Tick() { bar.advance(); }
    } tick{track_bar};
    std::vector<Ray> rays;
    for (int g : comps[c]) {
      int p = probe_of[g];
      rays.push_back({cap.probes[p].position, features[p].dirs[g - offset[p]], p, g});
    }
    Vec3 x;
    if (!refine_track(rays, opts.min_views, tol, &x)) return;
    // Extension: every other probe that has a matching feature where the point projects joins.
    std::vector<int> track;
    std::vector<uint8_t> in(n, 0);
    for (const Ray& r : rays) track.push_back(r.feature), in[r.probe] = 1;
    const FeatureKind kind = features[probe_of[track[0]]].kinds[track[0] - offset[probe_of[track[0]]]];
    for (int p = 0; p < n; ++p) {
      if (in[p]) continue;
      Vec3 v = normalize(x - cap.probes[p].position);
      int k;
      nearest_feature(p, v, kind, track, &k);
      if (k >= 0) rays.push_back({cap.probes[p].position, features[p].dirs[k], p, offset[p] + k});
    }
    if (!refine_track(rays, opts.min_views, tol, &x)) return;
    // A point must be confirmed by enough of the probes, spread in two directions over the plane:
    // ghosts of a periodic texture are consistent only along one baseline direction.
    if (static_cast<double>(rays.size()) < opts.min_confirmation * n) return;
    {
      Vec2 m;
      for (const Ray& r : rays) m = m + cap.plane.to_plane(r.o);
      m = m * (1.0 / rays.size());
      double sxx = 0, syy = 0, sxy = 0;
      for (const Ray& r : rays) {
        Vec2 q = cap.plane.to_plane(r.o) - m;
        sxx += q.x * q.x, syy += q.y * q.y, sxy += q.x * q.y;
      }
      double tr = sxx + syy, det = sxx * syy - sxy * sxy;
      double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
      double l1 = tr / 2 + disc, l2 = std::max(0.0, tr / 2 - disc);
      if (!cap.plane.degenerate && std::sqrt(l2) < opts.min_spread * std::sqrt(l1)) return;
    }
    double par = 0;
    for (size_t k = 0; k < rays.size(); ++k)
      for (size_t m = k + 1; m < rays.size(); ++m)
        par = std::max(par, std::acos(std::clamp(dot(normalize(x - rays[k].o), normalize(x - rays[m].o)), -1.0, 1.0)));
    if (par < opts.min_parallax_px * px * 2) return;
    res[c].ok = true;
    res[c].x = x;
    res[c].views = static_cast<int>(rays.size());
    for (const Ray& r : rays) res[c].residuals.push_back(ray_angle(r, x) / px);
  });
  track_bar.done();
  std::vector<double> all_res;
  for (const auto& r : res)
    if (r.ok) {
      out.points.push_back(r.x);
      out.views.push_back(r.views);
      all_res.insert(all_res.end(), r.residuals.begin(), r.residuals.end());
    }
  out.stats.points = out.points.size();
  if (!all_res.empty()) {
    std::nth_element(all_res.begin(), all_res.begin() + all_res.size() / 2, all_res.end());
    out.stats.median_residual_px = all_res[all_res.size() / 2];
  }
  return out;
}

}  // namespace pf
