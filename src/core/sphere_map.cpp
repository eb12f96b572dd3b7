#include "core/sphere_map.h"

#include <algorithm>
#include <cmath>

namespace pf {

std::optional<Projection> parse_projection(const std::string& name) {
  if (name == "equirect" || name == "equirectangular" || name == "latlong") return Projection::Equirect;
  if (name == "angular" || name == "angularmap" || name == "lightprobe") return Projection::Angular;
  return std::nullopt;
}

const char* projection_name(Projection p) { return p == Projection::Equirect ? "equirect" : "angular"; }

std::optional<Vec3> SphereMap::direction(double x, double y) const {
  if (proj_ == Projection::Equirect) {
    double theta = kPi * y / h_;
    double phi = kPi * (1.0 - 2.0 * x / w_);
    double st = std::sin(theta);
    return Vec3(st * std::cos(phi), st * std::sin(phi), std::cos(theta));
  }
  double a = 2.0 * x / w_ - 1.0;  // image right
  double b = 1.0 - 2.0 * y / h_;  // image up
  double rho = std::sqrt(a * a + b * b);
  if (rho > 1.0) return std::nullopt;
  if (rho < 1e-12) return Vec3(1, 0, 0);
  double alpha = kPi * rho;
  double s = std::sin(alpha) / rho;
  return Vec3(std::cos(alpha), -s * a, s * b);
}

bool SphereMap::pixel_valid(int c, int r) const {
  if (proj_ == Projection::Equirect) return true;
  return direction(c + 0.5, r + 0.5).has_value();
}

Vec2 SphereMap::coordinates(const Vec3& w) const {
  if (proj_ == Projection::Equirect) {
    double theta = std::acos(std::clamp(w.z, -1.0, 1.0));
    double phi = std::atan2(w.y, w.x);
    return {0.5 * w_ * (1.0 - phi * kInvPi), h_ * theta * kInvPi};
  }
  double alpha = std::acos(std::clamp(w.x, -1.0, 1.0));
  double rho = alpha * kInvPi;
  double s = std::sqrt(w.y * w.y + w.z * w.z);
  double a = 0, b = 0;
  if (s > 1e-15) {
    a = rho * (-w.y) / s;
    b = rho * w.z / s;
  } else if (w.x < 0) {
    a = 1.0;  // straight back: any rim point; pick image right
  }
  return {(a + 1.0) * 0.5 * w_, (1.0 - b) * 0.5 * h_};
}

double SphereMap::jacobian(double x, double y) const {
  if (proj_ == Projection::Equirect) {
    double theta = kPi * y / h_;
    return std::sin(theta) * (kPi / h_) * (2.0 * kPi / w_);
  }
  double a = 2.0 * x / w_ - 1.0, b = 1.0 - 2.0 * y / h_;
  double rho = std::sqrt(a * a + b * b);
  if (rho > 1.0) return 0.0;
  // dOmega = sin(alpha) d(alpha) d(psi) with alpha = pi*rho; image area element rho d(rho) d(psi).
  double ratio = rho < 1e-9 ? kPi : std::sin(kPi * rho) / rho;
  return kPi * ratio * (2.0 / w_) * (2.0 / h_);
}

bool SphereMap::direction_jacobian(double x, double y, Vec3* d, double* j) const {
  if (proj_ != Projection::Equirect) {
    auto dir = direction(x, y);
    *j = jacobian(x, y);
    if (!dir) return false;
    *d = *dir;
    return true;
  }
  double theta = kPi * y / h_;
  double phi = kPi * (1.0 - 2.0 * x / w_);
  double st = std::sin(theta);
  *d = Vec3(st * std::cos(phi), st * std::sin(phi), std::cos(theta));
  *j = st * (kPi / h_) * (2.0 * kPi / w_);
  return true;
}

double SphereMap::pixel_solid_angle(int c, int r) const {
  if (proj_ == Projection::Equirect) {
    double t0 = kPi * r / h_, t1 = kPi * (r + 1) / h_;
    return (std::cos(t0) - std::cos(t1)) * 2.0 * kPi / w_;
  }
  // Rim pixels are partly outside the disc: integrate the Jacobian on a 4x4 sub-grid.
  double sum = 0;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) sum += jacobian(c + (i + 0.5) / 4, r + (j + 0.5) / 4);
  return sum / 16.0;
}

namespace {

// The image's own size (a map's images all have its size; the texture of a mesh is looked up
// through a map made for it).
template <class Img>
Rgb bilinear(Projection proj, const Img& img, double x, double y) {
  const SphereMap sized(proj, img.width, img.height);
  const SphereMap::Taps t = sized.taps(x, y);
  const Rgb a = img.at(t.x0, t.y0), b = img.at(t.x1, t.y0);
  const Rgb c = img.at(t.x0, t.y1), d = img.at(t.x1, t.y1);
  return (a * (1 - t.tx) + b * t.tx) * (1 - t.ty) + (c * (1 - t.tx) + d * t.tx) * t.ty;
}

}  // namespace

Rgb SphereMap::lookup_xy(const Image& img, double x, double y) const { return bilinear(proj_, img, x, y); }
Rgb SphereMap::lookup_xy(const ProbeImage& img, double x, double y) const { return bilinear(proj_, img, x, y); }

Rgb SphereMap::lookup(const Image& img, const Vec3& w) const {
  Vec2 p = coordinates(w);
  return lookup_xy(img, p.x, p.y);
}

Rgb SphereMap::lookup(const ProbeImage& img, const Vec3& w) const {
  Vec2 p = coordinates(w);
  return lookup_xy(img, p.x, p.y);
}

size_t SphereMap::pixel_index(const Vec3& w) const {
  Vec2 p = coordinates(w);
  int c = std::clamp(static_cast<int>(std::floor(p.x)), 0, w_ - 1);
  int r = std::clamp(static_cast<int>(std::floor(p.y)), 0, h_ - 1);
  return static_cast<size_t>(r) * w_ + c;
}

}  // namespace pf
