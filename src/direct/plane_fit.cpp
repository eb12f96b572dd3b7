#include "direct/plane_fit.h"

#include <Eigen/Dense>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "direct/virtual_plane.h"

namespace pf {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

Vec3 blob_direction(const DirectRays& rays, const DirectBlob& b) {
  Vec3 s;
  for (size_t r = b.first; r < b.first + b.count; ++r) s = s + rays.rays[r].dir * (luminance(rays.rays[r].L) * rays.rays[r].solid_angle);
  double l = length(s);
  return l > 0 ? s / l : Vec3();
}
}  // namespace

std::optional<Vec3> ray_meeting_point(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs) {
  // sum_k w_k (I - d d^T) (x - p_k) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int bi : blobs) {
    const auto& blob = rays.blobs[bi];
    Vec3 d = blob_direction(rays, blob);
    double w = luminance(blob.power);
    if (!(w > 0) || length(d) == 0) continue;
    Eigen::Vector3d de(d.x, d.y, d.z);
    const Vec3& p = cap.probes[blob.probe].position;
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - de * de.transpose();
    A += w * M;
    b += w * M * Eigen::Vector3d(p.x, p.y, p.z);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  if (!(sv(0) > 0) || sv(2) < 1e-9 * sv(0)) return std::nullopt;
  Eigen::Vector3d x = svd.solve(b);
  if (!x.allFinite()) return std::nullopt;
  return Vec3(x(0), x(1), x(2));
}

double median_blob_width(const DirectRays& rays, const std::vector<int>& blobs) {
  std::vector<double> w;
  for (int b : blobs) w.push_back(std::sqrt(static_cast<double>(rays.blobs[b].count)));
  if (w.empty()) return 0;
  std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
  return w[w.size() / 2];
}

double footprint_spread(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                        const Vec3& normal, const PoseFitOptions& opt) {
  VirtualPlane pl = VirtualPlane::through(centre, normal, cap.plane);
  double cw = 0, cm[3] = {0, 0, 0};
  struct Cov { double w, xx, xy, yy; };
  std::vector<Cov> covs;
  for (int bi : blobs) {
    const auto& blob = rays.blobs[bi];
    const Vec3& o = cap.probes[blob.probe].position;
    if (blob.count < static_cast<size_t>(opt.min_blob_pixels)) {
      // No vote, but every ray of the cluster must meet the plane from its front.
      for (size_t r = blob.first; r < blob.first + blob.count; ++r)
        if (!(pl.hit(o, rays.rays[r].dir) > 0)) return kInf;
      continue;
    }
    const size_t stride = std::max<size_t>(1, blob.count / std::max<size_t>(1, opt.rays_per_blob));
    double sa = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    for (size_t r = blob.first; r < blob.first + blob.count; r += stride) {
      const auto& ray = rays.rays[r];
      double t = pl.hit(o, ray.dir);
      if (!(t > 0)) return kInf;  // a voting probe behind the plane: not this emitter's pose
      Vec2 q = pl.to_plane(o + ray.dir * t);
      double a = ray.solid_angle * t * t / dot(ray.dir, pl.normal);
      sa += a, sx += a * q.x, sy += a * q.y, sxx += a * q.x * q.x, sxy += a * q.x * q.y, syy += a * q.y * q.y;
    }
    if (!(sa > 0)) continue;
    double mx = sx / sa, my = sy / sa;
    Cov c{static_cast<double>(blob.count), sxx / sa - mx * mx, sxy / sa - mx * my, syy / sa - my * my};
    covs.push_back(c);
    cw += c.w, cm[0] += c.w * c.xx, cm[1] += c.w * c.xy, cm[2] += c.w * c.yy;
  }
  if (covs.size() < 2 || !(cw > 0)) return kInf;
  for (double& v : cm) v /= cw;
  auto f2 = [](double xx, double xy, double yy) { return xx * xx + 2 * xy * xy + yy * yy; };
  double num = 0;
  for (const auto& c : covs) num += c.w * f2(c.xx - cm[0], c.xy - cm[1], c.yy - cm[2]);
  double den = cw * f2(cm[0], cm[1], cm[2]);
  return den > 0 ? num / den : kInf;
}

namespace {
// Stage 4's objective as a function of the offset s along a fixed normal, read in O(blobs) per
// offset instead of O(rays). On the plane through centre + s n (frame e1, e2 of the normal alone) a
// ray from o along d meets it at t = u / (d.n), u = s + n.(centre - o) (hit() needs d.n > 1e-9 and
// u > 0); its point is q = (e1.(o - centre), e2.(o - centre)) + u (e1.d, e2.d) / (d.n), its power
// w t^2 / (d.n) = u^2 w / (d.n)^3 (w = L x solid angle). The u^2 cancels in a blob's power-weighted
// centroid, which is therefore linear in u: P + u B with B the mean of (e1.d, e2.d) / (d.n) under
// the weights w / (d.n)^3. So one pass over the rays per normal gives every offset's value (the
// offset search evaluates ~50 offsets per normal, and the normal scan ~300 normals per cluster: on
// the 9x9 window room at 512x256 this was 74% of the build's CPU time).
class CentroidSpread {
 public:
  CentroidSpread(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                 const Vec3& normal, const PoseFitOptions& opt) {
    const VirtualPlane pl = VirtualPlane::through(centre, normal, cap.plane);
    for (int bi : blobs) {
      const auto& blob = rays.blobs[bi];
      const Vec3& o = cap.probes[blob.probe].position;
      const bool votes = blob.count >= static_cast<size_t>(opt.min_blob_pixels);
      const size_t stride = votes ? std::max<size_t>(1, blob.count / std::max<size_t>(1, opt.rays_per_blob)) : 1;
      // Every ray checked must meet the plane from its front at every offset, or at none.
      const double u0 = dot(centre - o, pl.normal);
      u_min_ = std::max(u_min_, -u0);
      double sw = 0, bx = 0, by = 0;
      for (size_t r = blob.first; r < blob.first + blob.count; r += stride) {
        const auto& ray = rays.rays[r];
        const double dn = dot(ray.dir, pl.normal);
        if (!(dn > 1e-9)) {
          never_ = true;
          return;
        }
        if (!votes) continue;
        const double w = luminance(ray.L) * ray.solid_angle / (dn * dn * dn);
        sw += w, bx += w * dot(ray.dir, pl.e1) / dn, by += w * dot(ray.dir, pl.e2) / dn;
      }
      if (!votes || !(sw > 0)) continue;
      const Vec3 rel = o - centre;
      views_.push_back({static_cast<double>(blob.count), u0, Vec2(dot(rel, pl.e1), dot(rel, pl.e2)), Vec2(bx / sw, by / sw)});
    }
  }
  // The objective on the plane through centre + normal x s (infinity when a ray misses it).
  double operator()(double s) const {
    if (never_ || !(s > u_min_)) return kInf;
    double sw = 0, sx = 0, sy = 0, sq = 0;
    for (const auto& v : views_) {
      const double u = s + v.u0;
      const double mx = v.p.x + u * v.b.x, my = v.p.y + u * v.b.y;
      sw += v.w, sx += v.w * mx, sy += v.w * my, sq += v.w * (mx * mx + my * my);
    }
    if (!(sw > 0)) return kInf;
    const double ax = sx / sw, ay = sy / sw;
    return std::max(0.0, sq / sw - ax * ax - ay * ay);
  }

 private:
  struct View {
    double w, u0;  // pixel count, n.(centre - probe)
    Vec2 p, b;     // centroid = p + (s + u0) b
  };
  std::vector<View> views_;
  double u_min_ = -kInf;  // offsets at or below it put a probe on or behind the plane
  bool never_ = false;    // a ray parallel to the plane or leaving it
};
}  // namespace

double centroid_spread(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                       const Vec3& normal, const PoseFitOptions& opt) {
  return CentroidSpread(cap, rays, blobs, centre, normal, opt)(0.0);
}

std::vector<int> footprint_voters(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs,
                                  const Vec3& centre, const Vec3& normal, const PoseFitOptions& opt) {
  VirtualPlane pl = VirtualPlane::through(centre, normal, cap.plane);
  std::vector<std::pair<int, double>> area;
  for (int bi : blobs) {
    const auto& blob = rays.blobs[bi];
    if (blob.count < static_cast<size_t>(opt.min_blob_pixels)) continue;
    const Vec3& o = cap.probes[blob.probe].position;
    double a = 0;
    for (size_t r = blob.first; r < blob.first + blob.count; ++r) {
      const auto& ray = rays.rays[r];
      double t = pl.hit(o, ray.dir);
      if (t > 0) a += ray.solid_angle * t * t / dot(ray.dir, pl.normal);
    }
    if (a > 0) area.push_back({bi, a});
  }
  std::vector<int> out;
  if (area.empty()) return out;
  std::vector<double> v;
  for (auto& [b, a] : area) v.push_back(a);
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  const double med = v[v.size() / 2];
  for (auto& [b, a] : area)
    if (a <= med * opt.voter_area_ratio && a * opt.voter_area_ratio >= med) out.push_back(b);
  return out;
}

Vec3 fit_plane_offset(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                      const Vec3& normal, const PoseFitOptions& opt) {
  Vec3 mean_probe;
  for (int b : blobs) mean_probe = mean_probe + cap.probes[rays.blobs[b].probe].position;
  mean_probe = mean_probe / static_cast<double>(std::max<size_t>(1, blobs.size()));
  const double D = length(centre - mean_probe);
  const CentroidSpread f(cap, rays, blobs, centre, normal, opt);
  // A scan over +-half the distance, then golden-section steps in the best bracket.
  const int n = 21;
  std::vector<double> ss(n), fs(n);
  tbb::parallel_for(0, n, [&](int k) {
    ss[k] = D * (-0.5 + static_cast<double>(k) / (n - 1));
    fs[k] = f(ss[k]);
  });
  int best = static_cast<int>(std::min_element(fs.begin(), fs.end()) - fs.begin());
  if (!std::isfinite(fs[best])) return centre;
  double a = ss[std::max(0, best - 1)], b = ss[std::min(n - 1, best + 1)];
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 25; ++it) {
    if (f1 <= f2) b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = f(x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = f(x2);
  }
  double sb = f1 <= f2 ? x1 : x2;
  if (fs[best] < std::min(f1, f2)) sb = ss[best];
  return centre + normal * sb;
}

double tilt_evidence(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const PlanePose& pose,
                     const PoseFitOptions& opt) {
  const Vec3 n = cap.plane.normal;
  const double fit = footprint_spread(cap, rays, blobs, pose.centre, pose.normal, opt);
  const double par = footprint_spread(cap, rays, blobs, fit_plane_offset(cap, rays, blobs, pose.centre, n, opt), n, opt);
  if (!std::isfinite(par)) return std::numeric_limits<double>::infinity();
  return fit > 0 ? par / fit : (par > 0 ? std::numeric_limits<double>::infinity() : 1.0);
}

std::optional<PlanePose> fit_plane_pose(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs,
                                        const PoseFitOptions& opt) {
  auto c = ray_meeting_point(cap, rays, blobs);
  if (!c) return std::nullopt;
  auto n = fit_plane_normal(cap, rays, blobs, *c, opt);
  if (!n) return std::nullopt;
  return PlanePose{fit_plane_offset(cap, rays, blobs, *c, *n, opt), *n};
}

std::optional<Vec3> fit_plane_normal(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs,
                                     const Vec3& centre, const PoseFitOptions& opt, std::optional<Vec3> start) {
  Vec3 mean_probe;
  for (int b : blobs) mean_probe = mean_probe + cap.probes[rays.blobs[b].probe].position;
  mean_probe = mean_probe / static_cast<double>(std::max<size_t>(1, blobs.size()));
  const Vec3 u = normalize(centre - mean_probe);  // mean view direction: the normal's reference
  const double cos_max = std::cos(opt.max_view_angle * M_PI / 180);
  std::vector<Vec3> cand;
  if (start) cand.push_back(normalize(*start));
  const int n = start ? 0 : std::max(16, opt.scan_normals);
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int k = 0; k < n; ++k) {
    double z = 1 - (k + 0.5) * 2.0 / n, r = std::sqrt(std::max(0.0, 1 - z * z));
    Vec3 d(r * std::cos(golden * k), r * std::sin(golden * k), z);
    if (dot(d, u) >= cos_max) cand.push_back(d);
  }
  if (cand.empty()) return std::nullopt;
  // Each candidate normal is scored on its best plane: slid along it to where the footprint
  // centroids agree (stage 4). The meeting point is biased along the view, and at a wrong offset
  // the shapes can agree better on a wrong orientation than on the right one.
  auto f = [&](const Vec3& nn) {
    return footprint_spread(cap, rays, blobs, fit_plane_offset(cap, rays, blobs, centre, nn, opt), nn, opt);
  };
  std::vector<double> fv(cand.size());
  tbb::parallel_for(size_t(0), cand.size(), [&](size_t k) { fv[k] = f(cand[k]); });
  size_t best = std::min_element(fv.begin(), fv.end()) - fv.begin();
  if (!std::isfinite(fv[best])) return std::nullopt;
  // Pattern search on the sphere around the best scan direction, steps from the scan's spacing down
  // to 0.01 degree.
  Vec3 nb = cand[best];
  double fb = fv[best];
  for (double step = 4.0 * M_PI / 180; step > 1e-3 * M_PI / 180;) {
    Vec3 t1, t2;
    coordinate_system(nb, &t1, &t2);
    bool moved = false;
    for (const Vec3& dir : {t1, t1 * -1.0, t2, t2 * -1.0}) {
      Vec3 nn = normalize(nb * std::cos(step) + dir * std::sin(step));
      if (dot(nn, u) < cos_max) continue;
      double fn = f(nn);
      if (fn < fb) fb = fn, nb = nn, moved = true;
    }
    if (!moved) step *= 0.5;
  }
  return nb;
}

}  // namespace pf
