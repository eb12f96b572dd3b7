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

namespace {
// Stages 3 and 4's objectives for one normal as functions of the plane's offset s along it, read in
// O(blobs) per offset from one pass over the rays. On the plane through centre + s n (frame e1, e2 of
// the normal alone) a ray from o along d meets it at t = u / (d.n), u = s + n.(centre - o) (hit()
// needs d.n > 1e-9 and u > 0), at q = (e1.(o - centre), e2.(o - centre)) + u g, g = (e1.d, e2.d) /
// (d.n), with area solid_angle x t^2 / (d.n) = u^2 solid_angle / (d.n)^3. So the u^2 cancels in a
// view's centroid (power weights L x that area): P + u B, B the mean of g under the weights L x
// solid_angle / (d.n)^3; and its covariance (area weights) is u^2 G, G the covariance of g under
// solid_angle / (d.n)^3. The offset search evaluates ~50 offsets per normal and the normal search
// ~330 normals per cluster: on the 9x9 window room at 512x256 the per-offset pass over the rays was
// 74% of the build's CPU time.
struct PoseRays {
  struct View {
    Vec3 probe;
    double pixels = 0;  // the blob's pixel count (its weight)
    bool votes = false;  // at least min_blob_pixels pixels
    size_t first = 0, count = 0;  // into dir / power / area
  };
  std::vector<View> views;
  std::vector<Vec3> dir;
  std::vector<double> power, area;  // L x solid angle (luminance), solid angle
  PoseRays(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const PoseFitOptions& opt) {
    for (int bi : blobs) {
      const auto& blob = rays.blobs[bi];
      View v;
      v.probe = cap.probes[blob.probe].position;
      v.pixels = static_cast<double>(blob.count);
      v.votes = blob.count >= static_cast<size_t>(opt.min_blob_pixels);
      // A voting view: a deterministic stride subsample; one that does not vote is only checked
      // (every ray of the cluster must meet the plane from its front).
      const size_t stride = v.votes ? std::max<size_t>(1, blob.count / std::max<size_t>(1, opt.rays_per_blob)) : 1;
      v.first = dir.size();
      for (size_t r = blob.first; r < blob.first + blob.count; r += stride) {
        const auto& ray = rays.rays[r];
        dir.push_back(ray.dir);
        power.push_back(luminance(ray.L) * ray.solid_angle);
        area.push_back(ray.solid_angle);
      }
      v.count = dir.size() - v.first;
      views.push_back(v);
    }
  }
};

class PoseModel {
 public:
  PoseModel(const PoseRays& pr, const Vec3& centre, const Vec3& normal, const CapturePlane& capture) {
    const VirtualPlane pl = VirtualPlane::through(centre, normal, capture);
    for (const auto& v : pr.views) {
      const double u0 = dot(centre - v.probe, pl.normal);
      u_min_ = std::max(u_min_, -u0);
      double cw = 0, bx = 0, by = 0, fw = 0, fx = 0, fy = 0, fxx = 0, fxy = 0, fyy = 0;
      for (size_t r = v.first; r < v.first + v.count; ++r) {
        const Vec3& d = pr.dir[r];
        const double dn = dot(d, pl.normal);
        if (!(dn > 1e-9)) {
          never_ = true;
          return;
        }
        if (!v.votes) continue;
        const double inv3 = 1 / (dn * dn * dn), gx = dot(d, pl.e1) / dn, gy = dot(d, pl.e2) / dn;
        const double wc = pr.power[r] * inv3, wf = pr.area[r] * inv3;
        cw += wc, bx += wc * gx, by += wc * gy;
        fw += wf, fx += wf * gx, fy += wf * gy, fxx += wf * gx * gx, fxy += wf * gx * gy, fyy += wf * gy * gy;
      }
      if (!v.votes) continue;
      const Vec3 rel = v.probe - centre;
      if (cw > 0) centroids_.push_back({v.pixels, u0, Vec2(dot(rel, pl.e1), dot(rel, pl.e2)), Vec2(bx / cw, by / cw)});
      if (fw > 0) {
        const double mx = fx / fw, my = fy / fw;
        shapes_.push_back({v.pixels, u0, fxx / fw - mx * mx, fxy / fw - mx * my, fyy / fw - my * my});
      }
    }
  }
  bool valid(double s) const { return !never_ && s > u_min_; }
  // Stage 4: the spread of the voting views' centroids (centroid_spread).
  double centroids(double s) const {
    if (!valid(s)) return kInf;
    double sw = 0, sx = 0, sy = 0, sq = 0;
    for (const auto& c : centroids_) {
      const double u = s + c.u0, mx = c.p.x + u * c.b.x, my = c.p.y + u * c.b.y;
      sw += c.w, sx += c.w * mx, sy += c.w * my, sq += c.w * (mx * mx + my * my);
    }
    if (!(sw > 0)) return kInf;
    const double ax = sx / sw, ay = sy / sw;
    return std::max(0.0, sq / sw - ax * ax - ay * ay);
  }
  // Stage 3: the spread of the voting views' footprint shapes (footprint_spread).
  double shapes(double s) const {
    if (!valid(s) || shapes_.size() < 2) return kInf;
    double cw = 0, cm[3] = {0, 0, 0};
    for (const auto& c : shapes_) {
      const double u2 = (s + c.u0) * (s + c.u0);
      cw += c.w, cm[0] += c.w * u2 * c.xx, cm[1] += c.w * u2 * c.xy, cm[2] += c.w * u2 * c.yy;
    }
    if (!(cw > 0)) return kInf;
    for (double& v : cm) v /= cw;
    auto f2 = [](double xx, double xy, double yy) { return xx * xx + 2 * xy * xy + yy * yy; };
    double num = 0;
    for (const auto& c : shapes_) {
      const double u2 = (s + c.u0) * (s + c.u0);
      num += c.w * f2(u2 * c.xx - cm[0], u2 * c.xy - cm[1], u2 * c.yy - cm[2]);
    }
    const double den = cw * f2(cm[0], cm[1], cm[2]);
    return den > 0 ? num / den : kInf;
  }
  // Stage 4's search: a scan over +-half the distance D from the probes, then golden-section steps
  // in the best bracket; 0 when no offset scanned is valid.
  double best_offset(double D) const {
    const int n = 21;
    std::vector<double> ss(n), fs(n);
    for (int k = 0; k < n; ++k) ss[k] = D * (-0.5 + static_cast<double>(k) / (n - 1)), fs[k] = centroids(ss[k]);
    int best = static_cast<int>(std::min_element(fs.begin(), fs.end()) - fs.begin());
    if (!std::isfinite(fs[best])) return 0;
    double a = ss[std::max(0, best - 1)], b = ss[std::min(n - 1, best + 1)];
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = centroids(x1), f2 = centroids(x2);
    for (int it = 0; it < 25; ++it) {
      if (f1 <= f2) b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = centroids(x1);
      else a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = centroids(x2);
    }
    double sb = f1 <= f2 ? x1 : x2;
    if (fs[best] < std::min(f1, f2)) sb = ss[best];
    return sb;
  }

 private:
  struct Centroid {
    double w, u0;  // pixel count, n.(centre - probe)
    Vec2 p, b;     // centroid = p + (s + u0) b
  };
  struct Shape {
    double w, u0, xx, xy, yy;  // covariance = (s + u0)^2 (xx, xy, yy)
  };
  std::vector<Centroid> centroids_;
  std::vector<Shape> shapes_;
  double u_min_ = -kInf;  // offsets at or below it put a probe on or behind the plane
  bool never_ = false;    // a ray parallel to the plane or leaving it
};

// Stage 4's search range: the distance from the blobs' mean probe position to the centre.
double offset_range(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre) {
  Vec3 mean_probe;
  for (int b : blobs) mean_probe = mean_probe + cap.probes[rays.blobs[b].probe].position;
  mean_probe = mean_probe / static_cast<double>(std::max<size_t>(1, blobs.size()));
  return length(centre - mean_probe);
}
}  // namespace

double footprint_spread(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                        const Vec3& normal, const PoseFitOptions& opt) {
  return PoseModel(PoseRays(cap, rays, blobs, opt), centre, normal, cap.plane).shapes(0.0);
}

double centroid_spread(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const Vec3& centre,
                       const Vec3& normal, const PoseFitOptions& opt) {
  return PoseModel(PoseRays(cap, rays, blobs, opt), centre, normal, cap.plane).centroids(0.0);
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
  const PoseModel m(PoseRays(cap, rays, blobs, opt), centre, normal, cap.plane);
  return centre + normal * m.best_offset(offset_range(cap, rays, blobs, centre));
}

double tilt_evidence(const Capture& cap, const DirectRays& rays, const std::vector<int>& blobs, const PlanePose& pose,
                     const PoseFitOptions& opt) {
  const PoseRays pr(cap, rays, blobs, opt);
  const double fit = PoseModel(pr, pose.centre, pose.normal, cap.plane).shapes(0.0);
  const PoseModel par_model(pr, pose.centre, cap.plane.normal, cap.plane);
  const double par = par_model.shapes(par_model.best_offset(offset_range(cap, rays, blobs, pose.centre)));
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
  const PoseRays pr(cap, rays, blobs, opt);
  const double D = offset_range(cap, rays, blobs, centre);
  auto f = [&](const Vec3& nn) {
    const PoseModel m(pr, centre, nn, cap.plane);
    return m.shapes(m.best_offset(D));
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
