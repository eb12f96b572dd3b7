#include "indirect/bounding_mesh.h"

#include <Eigen/Dense>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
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
// The sweep's view of one sampled probe: luminance summed over blocks of f x f pixels, direct-light
// pixels and pixels outside an angular map's disc left out. r holds the indirect luminance over f^2,
// g the share of the block's pixels that are indirect; a bilinear lookup of both gives their mean
// near a direction. Why blocks: the variance of log luminance is biased by noise, not only widened
// by it: at 4 spp a plain floor 100 mm down came out at 106.7-115 mm over four render seeds, and at
// 64 spp at 99.1 (plain_dado 5x5 at 256x128, 2026-12-20); with 2x2 blocks 96.7-106.7. Averaging
// f^2 pixels is the window of a plane-sweep stereo cost; a block is 2 pixels across below 1024
// wide and 1/512 of the width above, so a wall's texture still decides its depth (4x4 blocks at
// 256 wide put all four seeds' floors at 106.7 mm).
struct SweepView {
  SphereMap map;
  Image img;
};

int sweep_block(const SphereMap& m) {
  for (int f = std::max(2, m.width() / 512); f > 1; --f)
    if (m.width() % f == 0 && m.height() % f == 0) return f;
  return 1;
}

SweepView sweep_view(const Capture& cap, size_t k, const PixelMasks& masks) {
  const int f = sweep_block(cap.map), w = cap.map.width() / f, h = cap.map.height() / f;
  SweepView v{SphereMap(cap.map.projection(), w, h), Image(w, h)};
  const Probe& p = cap.probes[k];
  const bool masked = k < masks.size() && !masks[k].empty();
  const float inv = 1.f / static_cast<float>(f * f);
  for (int r = 0; r < cap.map.height(); ++r)
    for (int c = 0; c < cap.map.width(); ++c) {
      if (!cap.map.pixel_valid(c, r) || (masked && masks[k][static_cast<size_t>(r) * cap.map.width() + c])) continue;
      Rgb& o = v.img.at(c / f, r / f);
      o.r += luminance(p.image.at(c, r)) * inv, o.g += inv;
    }
  p.image.release_pages();
  return v;
}

// Photo-consistency of surface points seen by the probes: per point, the variance of log luminance
// across the sampled probes (views[j] is probe k = j * step) that see it through indirect pixels
// (Lambertian surfaces agree). A view at grazing incidence to the surface (|cos| to its normal below
// min_cos) does not count: there a pixel spans a long stretch of the surface, and a plane just off
// the capture plane would be scored by every probe's view of the same plain horizon band. NaN where
// fewer than half of the sampled probes (and 3) count: the variance of a few neighbouring views is
// small whatever the depth (no baseline), so offsets are compared on points most of the capture sees.
std::vector<double> photo_variances(const Capture& cap, const std::vector<SweepView>& views, size_t step,
                                    const std::vector<Vec3>& pts, const std::vector<Vec3>& normals,
                                    double min_cos) {
  std::vector<double> out(pts.size(), std::numeric_limits<double>::quiet_NaN());
  const int min_views = std::max(3, (static_cast<int>(views.size()) + 1) / 2);
  // Each point on its own (the sweep scores ~100-250 offsets of a face one after another).
  tbb::parallel_for(size_t(0), pts.size(), [&](size_t i) {
    double sum = 0, sum2 = 0;
    int n = 0;
    for (size_t j = 0; j < views.size(); ++j) {
      const Probe& p = cap.probes[j * step];
      Vec3 v = normalize(pts[i] - p.position);
      if (std::abs(dot(v, normals[i])) < min_cos) continue;
      Rgb s = views[j].map.lookup(views[j].img, p.rotated ? p.world_from_camera.transposed() * v : v);
      if (s.g < 0.5f) continue;  // mostly direct light there
      double y = std::log(std::max(1e-6, static_cast<double>(s.r / s.g)));
      sum += y, sum2 += y * y, ++n;
    }
    if (n < min_views) return;
    double m = sum / n;
    out[i] = std::max(0.0, sum2 / n - m * m);
  });
  return out;
}

// The points a cost or a comparison runs over: all of them (kAll), or one of two interleaved halves
// of the face's directions (0: even indices, 1: odd), each spread over the whole face.
constexpr int kAll = -1;
bool in_half(size_t i, int half) { return half == kAll || static_cast<int>(i % 2) == half; }

// Mean of the finite entries (of one half); infinity when fewer than half of the entries are finite
// (an offset most of whose points no three probes see squarely is not scored).
double mean_cost(const std::vector<double>& var, int half = kAll) {
  double s = 0;
  size_t n = 0, all = 0;
  for (size_t i = 0; i < var.size(); ++i) {
    if (!in_half(i, half)) continue;
    ++all;
    if (std::isfinite(var[i])) s += var[i], ++n;
  }
  return n > 0 && 2 * n >= all ? s / n : std::numeric_limits<double>::infinity();
}

// Paired comparison of two offsets over the points (of one half) both score: the mean of (a - b) in
// units of its standard error (> 0: b is more photo-consistent). 0 with fewer than 8 common points.
double paired_z(const std::vector<double>& a, const std::vector<double>& b, int half = kAll) {
  double s = 0, s2 = 0;
  int n = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (in_half(i, half) && std::isfinite(a[i]) && std::isfinite(b[i])) {
      double d = a[i] - b[i];
      s += d, s2 += d * d, ++n;
    }
  if (n < 8) return 0;
  double m = s / n, var = std::max(0.0, s2 / n - m * m) * n / (n - 1);
  if (!(var > 0)) return m > 0 ? std::numeric_limits<double>::infinity() : 0;
  return m / std::sqrt(var / n);
}
// The plane sweep of the box's faces (the rule is described where build_bounding_mesh calls it).
// Distances are from the centre along a face's outward axis, > 0.
class FaceSweeper {
 public:
  FaceSweeper(const Capture& cap, const PixelMasks& masks, const MeshOptions& opts,
              const BoundingMesh& bm, const std::vector<Vec3>& dirs, const Vec3& c)
      : cap_(cap), opts_(opts), bm_(bm), dirs_(dirs), c_(c), step_(std::max<size_t>(1, cap.probes.size() / 24)) {
    views_.resize((cap.probes.size() + step_ - 1) / step_);
    tbb::parallel_for(size_t(0), views_.size(), [&](size_t j) { views_[j] = sweep_view(cap, j * step_, masks); });
  }

  // The face's new distance, or nullopt to keep the box's: offsets from inner (the capture volume)
  // out to far, the filler directions idx scored at each.
  std::optional<double> best_offset(const Box& box, int face, const std::vector<size_t>& idx, double inner,
                                    double far) const {
    const int a = face / 2;
    const bool hi_side = face % 2 == 1;
    const double base = hi_side ? box.hi[a] : -box.lo[a];
    const std::vector<double> at_base = score(box, face, idx, base);
    double best_d = base, best_cost = mean_cost(at_base);
    // Each half's own best offset (selected on that half only), for the cross-validated test.
    std::array<double, 2> half_cost = {mean_cost(at_base, 0), mean_cost(at_base, 1)};
    std::array<std::vector<double>, 2> at_half_best = {at_base, at_base};
    std::array<double, 2> half_best = {base, base};
    for (double d = std::max(inner, 1e-9 * far); d <= far; d *= 1 + opts_.sweep_step) {
      auto var = score(box, face, idx, d);
      for (int h = 0; h < 2; ++h)
        if (double ch = mean_cost(var, h); ch < half_cost[h]) half_cost[h] = ch, half_best[h] = d, at_half_best[h] = var;
      double cost = mean_cost(var);
      if (cost < best_cost) best_cost = cost, best_d = d;
    }
    // The box's face is an estimate when the probes can score it; one at the capture volume (no
    // stereo point beyond the stage on that side) is seen edge-on and never is. (So is a face
    // whose views at the box are masked as direct light: window_room's window wall, 9 filler
    // vertices, goes from 1550 to 358 mm, and its held-out error away from the lights is 0.034;
    // kept at 1550 as an estimate, 0.044: docs/benchmarks.md.)
    const bool estimate = std::isfinite(mean_cost(at_base));
    // Cross-validated paired z: each half's best offset against the box's on the other half's
    // points, averaged over the two splits (x sqrt 2: one z over all points). Selected and tested
    // on disjoint points, it has no selection bias from the ~100-250 offsets tried, so
    // sweep_min_z is a plain number of standard errors.
    const double z = estimate ? (paired_z(at_base, at_half_best[0], 1) + paired_z(at_base, at_half_best[1], 0)) /
                                    std::sqrt(2.0)
                              : std::numeric_limits<double>::infinity();
    const bool move = std::isfinite(best_cost) && best_d != base && z >= opts_.sweep_min_z;
    spdlog::debug("bounding mesh: face {} ({} filler vertices): box {:.1f}{}, most photo-consistent {:.1f} "
                  "(halves {:.1f}, {:.1f}), cross-validated paired z {:.2f} ({})",
                  face, idx.size(), base, estimate ? "" : " (not an estimate)", best_d, half_best[0], half_best[1], z,
                  move ? "moved" : "kept");
    return move ? std::optional<double>(best_d) : std::nullopt;
  }

 private:
  // Per direction of idx, the photo-consistency of where it meets the box with the face at d (a
  // direction that then meets a neighbouring face first keeps that point).
  std::vector<double> score(const Box& box, int face, const std::vector<size_t>& idx, double d) const {
    Box b = box;
    (face % 2 == 1 ? b.hi : b.lo)[face / 2] = face % 2 == 1 ? d : -d;
    std::vector<Vec3> sp, sn;
    for (size_t k : idx) {
      int f = -1;
      sp.push_back(c_ + dirs_[k] * ray_box_depth(dirs_[k], bm_.axis_u, bm_.axis_v, bm_.axis_n, b.lo, b.hi, &f));
      sn.push_back(f / 2 == 0 ? bm_.axis_u : f / 2 == 1 ? bm_.axis_v : bm_.axis_n);
    }
    return photo_variances(cap_, views_, step_, sp, sn, opts_.sweep_min_cos);
  }

  const Capture& cap_;
  const MeshOptions& opts_;
  const BoundingMesh& bm_;
  const std::vector<Vec3>& dirs_;
  const Vec3 c_;
  const size_t step_;
  std::vector<SweepView> views_;
};
}  // namespace

BoundingMesh build_bounding_mesh(const std::vector<Vec3>& points, const Capture& cap,
                                 const PixelMasks& masks, const MeshOptions& opts) {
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
  // a guess there, and no guess at all when no point lies beyond the stage on that side (the face
  // then sits at the capture volume). Each face holding filler vertices is swept along its axis
  // over offsets log-uniformly spaced (relative step sweep_step) from the capture volume out to
  // sweep_far x the farthest box face; at each offset the face's filler directions meet the box
  // with that face moved (a direction that then hits a neighbouring face first keeps that point),
  // and every point is scored by the variance of log luminance across the probes that see it
  // squarely enough (|cos| to the face's normal at least sweep_min_cos); an offset is scored when at
  // least half of its points are.
  // Confidence rule: the face moves from the box's estimate to the best offset only when the best
  // is clearly more photo-consistent, by a paired comparison over the same directions: the mean
  // difference of the points' variances at least sweep_min_z standard errors. A plain surface's
  // curve is flat and noisy away from the truth, and its minimum alone is a noise pick; and the
  // minimum of ~100-250 offsets compared with the box on the very points it was picked on wins by
  // chance (z 3.1 on plain_dado's wall, for a wrong move to 1968 mm, against 3.9-4.5 for
  // two_lights' table seen by 9 probes). So the comparison is cross-validated: the face's
  // directions are split into two interleaved halves, each half picks its own best offset, and
  // that offset is compared with the box on the other half's points. A face the probes cannot
  // score at the box's offset (the face left at the capture volume when no stereo point lies beyond
  // the stage on that side: every view of it is edge-on) has no estimate to keep and takes the best
  // scored offset.
  if (opts.sweep_step > 0 && !cap.probes.empty() && !cap.probes[0].image.empty()) {
    double far = 0;
    for (int a = 0; a < 3; ++a) far = std::max({far, std::abs(box.lo[a]), std::abs(box.hi[a])});
    far *= opts.sweep_far;
    const FaceSweeper sweep(cap, masks, opts, bm, dirs, c);
    for (int face = 0; face < 6; ++face) {
      const int a = face / 2;
      const bool hi_side = face % 2 == 1;
      std::vector<size_t> idx;
      for (size_t k = n_real; k < dirs.size(); ++k) {
        int f = -1;
        ray_box_depth(dirs[k], bm.axis_u, bm.axis_v, bm.axis_n, box.lo, box.hi, &f);
        if (f == face) idx.push_back(k);
      }
      const double inner = hi_side ? vol_hi[a] + margin : -(vol_lo[a] - margin);  // cannot cut the stage
      if (idx.size() >= 8)
        if (std::optional<double> d = sweep.best_offset(box, face, idx, inner, far)) {
          ++bm.swept_faces;
          (hi_side ? box.hi : box.lo)[a] = hi_side ? *d : -*d;
        }
      bar.advance();
    }
    // Every filler vertex on the box as the sweep left it (a closed box).
    for (size_t k = n_real; k < dirs.size(); ++k)
      depth[k] = ray_box_depth(dirs[k], bm.axis_u, bm.axis_v, bm.axis_n, box.lo, box.hi, nullptr);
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
                          "box faces moved by the plane sweep), {:.0f}% of directions covered",
                          bm.points_used, bm.outliers, bm.filler, bm.swept_faces, 100 * bm.coverage);
  return bm;
}

}  // namespace pf
