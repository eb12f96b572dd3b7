#include "indirect/bounding_mesh.h"

#include <Eigen/Dense>
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/progress.h"
#include "indirect/sphere_hull.h"

namespace pf {
namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * (v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

double median(std::vector<double> v) { return quantile(std::move(v), 0.5); }

std::vector<std::vector<int>> neighbours(size_t n, const std::vector<std::array<int, 3>>& tris) {
  std::vector<std::set<int>> s(n);
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) {
      s[t[k]].insert(t[(k + 1) % 3]);
      s[t[k]].insert(t[(k + 2) % 3]);
    }
  std::vector<std::vector<int>> out(n);
  for (size_t i = 0; i < n; ++i) out[i].assign(s[i].begin(), s[i].end());
  return out;
}

// Depth along d where the least-squares plane of pts meets the ray from c; NaN when ill-posed.
double plane_depth(const Vec3& c, const Vec3& d, const std::vector<Vec3>& pts, double max_rms) {
  if (pts.size() < 3) return std::numeric_limits<double>::quiet_NaN();
  Vec3 m;
  for (const auto& p : pts) m += p;
  m = m / static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) {
    Eigen::Vector3d q(p.x - m.x, p.y - m.y, p.z - m.z);
    C += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  // Neighbours that do not lie on one plane (an edge or corner of the room): leave the vertex.
  double rms = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / pts.size());
  if (rms > max_rms) return std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d nn = es.eigenvectors().col(0);
  Vec3 n(nn(0), nn(1), nn(2));
  double den = dot(n, d);
  if (std::abs(den) < 0.2) return std::numeric_limits<double>::quiet_NaN();
  double t = dot(n, m - c) / den;
  return t > 0 ? t : std::numeric_limits<double>::quiet_NaN();
}

struct Box {
  Vec3 lo, hi;  // in the (u, v, n) frame relative to the centre
};

}  // namespace

const char* mesh_kind_name(MeshKind k) {
  switch (k) {
    case MeshKind::Reconstructed: return "reconstructed";
    case MeshKind::FallbackBox: return "fallback box";
    case MeshKind::FallbackSphere: return "fallback sphere";
  }
  return "?";
}

std::vector<Vec3> fibonacci_directions(int n) {
  std::vector<Vec3> d(n);
  const double golden = kPi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    double z = 1 - (2.0 * i + 1) / n;
    double r = std::sqrt(std::max(0.0, 1 - z * z));
    double phi = golden * i;
    d[i] = Vec3(r * std::cos(phi), r * std::sin(phi), z);
  }
  return d;
}

double ray_box_depth(const Vec3& d, const Vec3& u, const Vec3& v, const Vec3& n, const Vec3& lo, const Vec3& hi,
                     int* face) {
  double t = std::numeric_limits<double>::infinity();
  Vec3 dl(dot(d, u), dot(d, v), dot(d, n));
  for (int a = 0; a < 3; ++a) {
    double ta = t;
    if (dl[a] > 1e-12) ta = hi[a] / dl[a];
    else if (dl[a] < -1e-12) ta = lo[a] / dl[a];
    if (ta < t) {
      t = ta;
      if (face) *face = 2 * a + (dl[a] > 0 ? 1 : 0);
    }
  }
  return t;
}

namespace {
// Photo-consistency of surface points seen by the probes: mean over the points of the variance of
// log luminance across the probes that see them through indirect pixels (Lambertian surfaces agree).
double photo_cost(const Capture& cap, const std::vector<std::vector<uint8_t>>& masks, const std::vector<Vec3>& pts) {
  double cost = 0;
  int used = 0;
  const size_t step = std::max<size_t>(1, cap.probes.size() / 24);
  for (const Vec3& s : pts) {
    double sum = 0, sum2 = 0;
    int n = 0;
    for (size_t k = 0; k < cap.probes.size(); k += step) {
      const Probe& p = cap.probes[k];
      Vec3 v = normalize(s - p.position);
      Vec3 vc = p.rotated ? p.world_from_camera.transposed() * v : v;
      if (k < masks.size() && !masks[k].empty() && masks[k][cap.map.pixel_index(vc)]) continue;
      double y = std::log(std::max(1e-6, static_cast<double>(luminance(p.lookup(cap.map, v)))));
      sum += y, sum2 += y * y, ++n;
    }
    if (n < 3) continue;
    double m = sum / n;
    cost += std::max(0.0, sum2 / n - m * m);
    ++used;
  }
  return used > 0 ? cost / used : std::numeric_limits<double>::infinity();
}
}  // namespace

BoundingMesh build_bounding_mesh(const std::vector<Vec3>& points, const Capture& cap,
                                 const std::vector<std::vector<uint8_t>>& masks, const MeshOptions& opts) {
  BoundingMesh bm;
  // Units: the two outlier passes, each box face's sweep (a face without filler counts at once),
  // each smoothing pass.
  Progress bar("indirect: mesh", 2 + 6 + opts.smooth_iterations, opts.progress);
  Vec3 c;
  for (const auto& p : cap.probes) c += p.position;
  c = c / static_cast<double>(std::max<size_t>(1, cap.probes.size()));
  bm.centre = c;
  bm.axis_u = cap.plane.e1, bm.axis_v = cap.plane.e2, bm.axis_n = cap.plane.normal;
  bm.points_in = points.size();
  double footprint = 0;
  for (const auto& p : cap.probes) footprint = std::max(footprint, length(p.position - c));
  if (!(footprint > 0)) footprint = 1;

  // The capture volume in the plane frame: the box fallback and the filler box must contain it.
  Vec3 vol_lo(1e300, 1e300, 1e300), vol_hi(-1e300, -1e300, -1e300);
  for (const auto& p : cap.probes) {
    Vec3 q(dot(p.position - c, bm.axis_u), dot(p.position - c, bm.axis_v), dot(p.position - c, bm.axis_n));
    vol_lo = min(vol_lo, q), vol_hi = max(vol_hi, q);
  }
  const double margin = 0.01 * footprint;
  std::vector<Vec3> pts;
  for (const auto& p : points)
    if (is_finite(p) && length(p - c) > margin) pts.push_back(p);

  const auto fill_dirs = fibonacci_directions(opts.fallback_directions);
  const double cos_gap = std::cos(opts.gap_deg * kPi / 180);
  auto covered = [&](const std::vector<Vec3>& dirs) {
    std::vector<uint8_t> cov(fill_dirs.size(), 0);
    for (size_t k = 0; k < fill_dirs.size(); ++k)
      for (const auto& d : dirs)
        if (dot(d, fill_dirs[k]) > cos_gap) {
          cov[k] = 1;
          break;
        }
    return cov;
  };

  // Robust box: in the plane frame, each face at the 2% / 98% quantile of the points' coordinates.
  auto fit_box = [&](const std::vector<Vec3>& ps) {
    Box b;
    std::vector<double> cu, cv, cn;
    for (const auto& p : ps) {
      cu.push_back(dot(p - c, bm.axis_u)), cv.push_back(dot(p - c, bm.axis_v)), cn.push_back(dot(p - c, bm.axis_n));
    }
    b.lo = Vec3(quantile(cu, 0.02), quantile(cv, 0.02), quantile(cn, 0.02));
    b.hi = Vec3(quantile(cu, 0.98), quantile(cv, 0.98), quantile(cn, 0.98));
    // The box must contain the capture volume.
    for (int a = 0; a < 3; ++a) {
      b.lo[a] = std::min(b.lo[a], vol_lo[a] - margin);
      b.hi[a] = std::max(b.hi[a], vol_hi[a] + margin);
    }
    return b;
  };
  auto star_mesh = [&](const std::vector<Vec3>& dirs, const std::vector<double>& depth) {
    TriMesh m;
    auto tris = sphere_delaunay(dirs);
    std::vector<int> remap(dirs.size(), -1);
    for (auto& t : tris)
      for (int& k : t) {
        if (remap[k] < 0) {
          remap[k] = static_cast<int>(m.vertices.size());
          m.vertices.push_back(c + dirs[k] * depth[k]);
        }
        k = remap[k];
      }
    m.triangles = std::move(tris);
    return m;
  };

  std::vector<Vec3> dirs;
  for (const auto& p : pts) dirs.push_back(normalize(p - c));
  auto cov = covered(dirs);
  bm.coverage = fill_dirs.empty() ? 0 : std::count(cov.begin(), cov.end(), 1) / double(fill_dirs.size());

  auto fallback = [&](const std::string& why) {
    std::vector<double> depth(fill_dirs.size());
    if (pts.size() >= 12) {
      Box b = fit_box(pts);
      for (size_t k = 0; k < fill_dirs.size(); ++k)
        depth[k] = ray_box_depth(fill_dirs[k], bm.axis_u, bm.axis_v, bm.axis_n, b.lo, b.hi, nullptr);
      bm.kind = MeshKind::FallbackBox;
      bm.report = fmt::format("fallback box {:.4g} x {:.4g} x {:.4g} fitted to {} points ({})", b.hi.x - b.lo.x,
                              b.hi.y - b.lo.y, b.hi.z - b.lo.z, pts.size(), why);
    } else {
      // Without any point the room's size is unknown: a room-sized sphere (2.5 m, or 4x the
      // footprint radius for a large capture), in the capture's units.
      double mm = cap.manifest.mm_per_unit > 0 ? cap.manifest.mm_per_unit : 1.0;
      double r = opts.fallback_radius > 0 ? opts.fallback_radius : std::max(4 * footprint, 2500.0 / mm);
      std::fill(depth.begin(), depth.end(), r);
      bm.kind = MeshKind::FallbackSphere;
      bm.report = fmt::format("fallback sphere of radius {:.4g} ({})", r, why);
    }
    bm.mesh = star_mesh(fill_dirs, depth);
    bm.points_used = bm.kind == MeshKind::FallbackBox ? pts.size() : 0;
    return bm;
  };
  if (static_cast<int>(pts.size()) < opts.min_points)
    return fallback(fmt::format("{} stereo points, fewer than {}", pts.size(), opts.min_points));
  if (bm.coverage < opts.min_coverage)
    return fallback(fmt::format("points cover {:.0f}% of the directions, less than {:.0f}%", 100 * bm.coverage,
                                100 * opts.min_coverage));

  // Outlier removal against the neighbours on the sphere, twice (a removed point changes them).
  std::vector<double> depth(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) depth[i] = length(pts[i] - c);
  for (int pass = 0; pass < 2; ++pass) {
    auto tris = sphere_delaunay(dirs);
    auto nb = neighbours(dirs.size(), tris);
    std::vector<Vec3> keep_d;
    std::vector<double> keep_r;
    for (size_t i = 0; i < dirs.size(); ++i) {
      std::vector<double> r;
      for (int j : nb[i]) r.push_back(depth[j]);
      if (r.size() >= 3) {
        double m = median(r);
        if (std::abs(depth[i] / m - 1) > opts.outlier_ratio) {
          ++bm.outliers;
          continue;
        }
      }
      keep_d.push_back(dirs[i]);
      keep_r.push_back(depth[i]);
    }
    dirs.swap(keep_d);
    depth.swap(keep_r);
    bar.advance();
  }
  bm.points_used = dirs.size();
  if (static_cast<int>(dirs.size()) < opts.min_points)
    return fallback(fmt::format("{} points left after outlier removal, fewer than {}", dirs.size(), opts.min_points));

  // Filler vertices on the box fitted to the points, where no point is near.
  std::vector<Vec3> kept_pts;
  for (size_t i = 0; i < dirs.size(); ++i) kept_pts.push_back(c + dirs[i] * depth[i]);
  Box box = fit_box(kept_pts);
  cov = covered(dirs);
  const size_t n_real = dirs.size();
  for (size_t k = 0; k < fill_dirs.size(); ++k)
    if (!cov[k]) {
      dirs.push_back(fill_dirs[k]);
      depth.push_back(ray_box_depth(fill_dirs[k], bm.axis_u, bm.axis_v, bm.axis_n, box.lo, box.hi, nullptr));
    }
  bm.filler = dirs.size() - n_real;
  // Untextured faces (a plain floor or ceiling) hold no stereo points, so the box's quantile is only
  // a guess there: sweep each face holding filler vertices along its axis and keep the offset whose
  // surface points the probes agree on most (a plane sweep on photo-consistency).
  if (opts.sweep_steps > 0 && !cap.probes.empty() && !cap.probes[0].image.empty()) {
    for (int face = 0; face < 6; ++face) {
      const int a = face / 2;
      const bool hi_side = face % 2 == 1;
      const Vec3 ax = a == 0 ? bm.axis_u : a == 1 ? bm.axis_v : bm.axis_n;
      std::vector<size_t> idx;
      for (size_t k = n_real; k < dirs.size(); ++k) {
        int f = -1;
        ray_box_depth(dirs[k], bm.axis_u, bm.axis_v, bm.axis_n, box.lo, box.hi, &f);
        if (f == face) idx.push_back(k);
      }
      if (idx.size() < 8) {
        bar.advance();
        continue;
      }
      const double base = hi_side ? box.hi[a] : box.lo[a];
      const double inner = hi_side ? vol_hi[a] + margin : vol_lo[a] - margin;  // the face cannot cut the stage
      // The offsets' costs are independent: evaluated in parallel, the first lowest in sweep order
      // kept (as a sequential sweep would).
      const int n_steps = 2 * opts.sweep_steps + 1;
      std::vector<double> vs(n_steps), costs(n_steps, std::numeric_limits<double>::infinity());
      std::vector<char> tried(n_steps, 0);
      tbb::parallel_for(0, n_steps, [&](int k) {
        const int st = k - opts.sweep_steps;
        const double v = inner + (base - inner) * (1 + opts.sweep_range * st / opts.sweep_steps);
        vs[k] = v;
        if ((v - inner) * (base - inner) <= 0) return;
        std::vector<Vec3> sp;
        for (size_t q : idx) {
          double da = dot(dirs[q], ax);
          if (std::abs(da) > 1e-6) sp.push_back(c + dirs[q] * (v / da));
        }
        costs[k] = photo_cost(cap, masks, sp);
        tried[k] = 1;
      });
      double best_v = base, best_cost = std::numeric_limits<double>::infinity();
      for (int k = 0; k < n_steps; ++k)
        if (tried[k] && costs[k] < best_cost) best_cost = costs[k], best_v = vs[k];
      for (size_t k : idx) depth[k] = best_v / dot(dirs[k], ax);
      if (best_v != base) {
        ++bm.swept_faces;
        (hi_side ? box.hi : box.lo)[a] = best_v;
      }
      bar.advance();
    }
  } else {
    bar.advance(6);
  }

  // Smoothing: each real vertex moves along its ray towards the plane of its neighbours.
  for (int it = 0; it < opts.smooth_iterations; ++it) {
    auto tris = sphere_delaunay(dirs);
    auto nb = neighbours(dirs.size(), tris);
    std::vector<double> next = depth;
    for (size_t i = 0; i < n_real; ++i) {
      std::vector<Vec3> q;
      for (int j : nb[i]) q.push_back(c + dirs[j] * depth[j]);
      double t = plane_depth(c, dirs[i], q, opts.smooth_planarity * depth[i]);
      if (std::isfinite(t) && std::abs(t / depth[i] - 1) < opts.outlier_ratio)
        next[i] = (1 - opts.smooth_lambda) * depth[i] + opts.smooth_lambda * t;
    }
    depth.swap(next);
    bar.advance();
  }
  bar.done();
  bm.mesh = star_mesh(dirs, depth);
  bm.kind = MeshKind::Reconstructed;
  bm.report = fmt::format("reconstructed from {} stereo points ({} outliers removed, {} filler vertices on {} "
                          "plane-swept box faces), {:.0f}% of directions covered",
                          bm.points_used, bm.outliers, bm.filler, bm.swept_faces, 100 * bm.coverage);
  return bm;
}

}  // namespace pf
