#include "render/bsdf.h"

#include <cmath>

#include "core/sampling.h"

namespace pf::render {

namespace {
constexpr double kSmoothRoughness = 1e-3;  // below this a lobe is treated as perfectly specular

double cos_theta(const Vec3& w) { return w.z; }
double abs_cos(const Vec3& w) { return std::abs(w.z); }
double cos2_theta(const Vec3& w) { return w.z * w.z; }
double sin2_theta(const Vec3& w) { return std::max(0.0, 1 - cos2_theta(w)); }
double tan2_theta(const Vec3& w) { return sin2_theta(w) / cos2_theta(w); }
Vec3 reflect(const Vec3& wo, const Vec3& n) { return -wo + n * (2 * dot(wo, n)); }
Vec3 face_forward(const Vec3& n, const Vec3& v) { return dot(n, v) < 0 ? -n : n; }

// Refracts wi about n (same side as wi) with relative index eta (transmitted over incident).
bool refract(const Vec3& wi, Vec3 n, double eta, Vec3* wt) {
  double cos_i = dot(n, wi);
  if (cos_i < 0) eta = 1 / eta, cos_i = -cos_i, n = -n;
  double sin2_i = std::max(0.0, 1 - cos_i * cos_i);
  double sin2_t = sin2_i / (eta * eta);
  if (sin2_t >= 1) return false;
  double cos_t = std::sqrt(1 - sin2_t);
  *wt = -wi / eta + n * (cos_i / eta - cos_t);
  return true;
}

Rgb schlick(const Rgb& f0, double cos_i) {
  double m = std::pow(std::clamp(1 - std::abs(cos_i), 0.0, 1.0), 5.0);
  return f0 + (Rgb(1.f) - f0) * float(m);
}
}  // namespace

double fresnel_dielectric(double cos_i, double eta) {
  cos_i = std::clamp(cos_i, -1.0, 1.0);
  if (cos_i < 0) eta = 1 / eta, cos_i = -cos_i;
  double sin2_i = 1 - cos_i * cos_i;
  double sin2_t = sin2_i / (eta * eta);
  if (sin2_t >= 1) return 1;
  double cos_t = std::sqrt(std::max(0.0, 1 - sin2_t));
  double r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  double r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return (r_parl * r_parl + r_perp * r_perp) / 2;
}

double Ggx::D(const Vec3& wm) const {
  double t2 = tan2_theta(wm);
  if (std::isinf(t2)) return 0;
  double c4 = cos2_theta(wm) * cos2_theta(wm);
  double e = t2 / (alpha * alpha);
  return 1 / (kPi * alpha * alpha * c4 * (1 + e) * (1 + e));
}

double Ggx::Lambda(const Vec3& w) const {
  double t2 = tan2_theta(w);
  if (std::isinf(t2) || std::isnan(t2)) return 0;
  return (std::sqrt(1 + alpha * alpha * t2) - 1) / 2;
}

double Ggx::D_visible(const Vec3& w, const Vec3& wm) const {
  return G1(w) / abs_cos(w) * D(wm) * std::abs(dot(w, wm));
}

Vec3 Ggx::sample_visible(const Vec3& w, Vec2 u) const {
  // Stretch to the hemisphere configuration, sample the projected disk, unstretch.
  Vec3 wh = normalize(Vec3(alpha * w.x, alpha * w.y, w.z));
  if (wh.z < 0) wh = -wh;
  Vec3 t1 = wh.z < 0.99999 ? normalize(cross(Vec3(0, 0, 1), wh)) : Vec3(1, 0, 0);
  Vec3 t2 = cross(wh, t1);
  Vec2 p = sample_uniform_disk_concentric(u);
  double h = std::sqrt(1 - p.x * p.x);
  double py = (1 + wh.z) / 2 * p.y + (1 - (1 + wh.z) / 2) * h;  // lerp((1+wh.z)/2, h, p.y)
  double pz = std::sqrt(std::max(0.0, 1 - p.x * p.x - py * py));
  Vec3 nh = t1 * p.x + t2 * py + wh * pz;
  return normalize(Vec3(alpha * nh.x, alpha * nh.y, std::max(1e-6, nh.z)));
}

Bsdf::Bsdf(const Material& m, const Vec3& p, const Vec3& ns, const Vec3& ng, const Vec2& uv) : ng_(ng) {
  colour_ = m.albedo(p, uv);
  n_ = ns;
  coordinate_system(n_, &t_, &b_);
  const bool smooth = m.roughness < kSmoothRoughness;
  alpha_ = std::max(m.roughness * m.roughness, 1e-4);
  eta_ = m.ior;
  if (m.transmission >= 0.5)
    kind_ = smooth ? Kind::SmoothDielectric : Kind::RoughDielectric;
  else if (m.metallic >= 0.5)
    kind_ = smooth ? Kind::Mirror : Kind::Conductor;
  else
    kind_ = Kind::Lambertian;
}

Rgb Bsdf::f_local(const Vec3& wo, const Vec3& wi) const {
  switch (kind_) {
    case Kind::Lambertian:
      return wo.z * wi.z > 0 ? colour_ * float(kInvPi) : Rgb(0.f);
    case Kind::Mirror:
    case Kind::SmoothDielectric:
      return Rgb(0.f);
    case Kind::Conductor: {
      if (wo.z * wi.z <= 0) return Rgb(0.f);
      Vec3 wm = wo + wi;
      if (length_squared(wm) == 0) return Rgb(0.f);
      wm = normalize(wm);
      Ggx g{alpha_};
      Rgb F = schlick(colour_, dot(wo, wm));
      return F * float(g.D(wm) * g.G(wo, wi) / (4 * abs_cos(wo) * abs_cos(wi)));
    }
    case Kind::RoughDielectric: {
      double co = cos_theta(wo), ci = cos_theta(wi);
      bool reflect = co * ci > 0;
      double etap = 1;
      if (!reflect) etap = co > 0 ? eta_ : 1 / eta_;
      Vec3 wm = wi * etap + wo;
      if (ci == 0 || co == 0 || length_squared(wm) == 0) return Rgb(0.f);
      wm = face_forward(normalize(wm), Vec3(0, 0, 1));
      if (dot(wm, wi) * ci < 0 || dot(wm, wo) * co < 0) return Rgb(0.f);
      Ggx g{alpha_};
      double F = fresnel_dielectric(dot(wo, wm), eta_);
      if (reflect)
        return Rgb(float(g.D(wm) * g.G(wo, wi) * F / std::abs(4 * ci * co)));
      double denom = dot(wi, wm) + dot(wo, wm) / etap;
      denom *= denom * ci * co;
      double ft = g.D(wm) * (1 - F) * g.G(wo, wi) * std::abs(dot(wi, wm) * dot(wo, wm) / denom);
      return Rgb(float(ft / (etap * etap)));  // radiance scaling on refraction
    }
  }
  return Rgb(0.f);
}

double Bsdf::pdf_local(const Vec3& wo, const Vec3& wi) const {
  switch (kind_) {
    case Kind::Lambertian:
      return wo.z * wi.z > 0 ? abs_cos(wi) * kInvPi : 0;
    case Kind::Mirror:
    case Kind::SmoothDielectric:
      return 0;
    case Kind::Conductor: {
      if (wo.z * wi.z <= 0) return 0;
      Vec3 wm = wo + wi;
      if (length_squared(wm) == 0) return 0;
      wm = face_forward(normalize(wm), Vec3(0, 0, 1));
      Ggx g{alpha_};
      Vec3 wos = wo.z < 0 ? -wo : wo;
      return g.D_visible(wos, wm) / (4 * std::abs(dot(wo, wm)));
    }
    case Kind::RoughDielectric: {
      double co = cos_theta(wo), ci = cos_theta(wi);
      bool reflect = co * ci > 0;
      double etap = 1;
      if (!reflect) etap = co > 0 ? eta_ : 1 / eta_;
      Vec3 wm = wi * etap + wo;
      if (ci == 0 || co == 0 || length_squared(wm) == 0) return 0;
      wm = face_forward(normalize(wm), Vec3(0, 0, 1));
      if (dot(wm, wi) * ci < 0 || dot(wm, wo) * co < 0) return 0;
      double R = fresnel_dielectric(dot(wo, wm), eta_), T = 1 - R;
      Ggx g{alpha_};
      Vec3 wos = co < 0 ? -wo : wo;
      if (reflect) return g.D_visible(wos, wm) / (4 * std::abs(dot(wo, wm))) * R / (R + T);
      double denom = dot(wi, wm) + dot(wo, wm) / etap;
      double dwm_dwi = std::abs(dot(wi, wm)) / (denom * denom);
      return g.D_visible(wos, wm) * dwm_dwi * T / (R + T);
    }
  }
  return 0;
}

Rgb Bsdf::f(const Vec3& wo, const Vec3& wi) const {
  // Reflection vs transmission is decided by the geometric normal, so shading normals never let
  // light leak through a surface.
  Vec3 lo = to_local(wo), li = to_local(wi);
  bool geo_reflect = dot(wo, ng_) * dot(wi, ng_) > 0;
  bool sh_reflect = lo.z * li.z > 0;
  if (geo_reflect != sh_reflect) return Rgb(0.f);
  return f_local(lo, li);
}

double Bsdf::pdf(const Vec3& wo, const Vec3& wi) const { return pdf_local(to_local(wo), to_local(wi)); }

std::optional<BsdfSample> Bsdf::sample(const Vec3& wo_world, double uc, Vec2 u) const {
  Vec3 wo = to_local(wo_world);
  if (wo.z == 0) return std::nullopt;
  BsdfSample s;
  s.delta = false;
  switch (kind_) {
    case Kind::Lambertian: {
      Vec3 wi = sample_cosine_hemisphere(u);
      if (wo.z < 0) wi.z = -wi.z;
      s.wi = to_world(wi);
      s.pdf = abs_cos(wi) * kInvPi;
      s.f = colour_ * float(kInvPi);
      break;
    }
    case Kind::Mirror: {
      Vec3 wi(-wo.x, -wo.y, wo.z);
      s.wi = to_world(wi);
      s.pdf = 1;
      s.f = colour_ / float(abs_cos(wi));
      s.delta = true;
      break;
    }
    case Kind::Conductor: {
      Ggx g{alpha_};
      Vec3 wos = wo.z < 0 ? -wo : wo;
      Vec3 wm = g.sample_visible(wos, u);
      if (wo.z < 0) wm = -wm;
      Vec3 wi = reflect(wo, wm);
      if (wi.z * wo.z <= 0) return std::nullopt;
      s.wi = to_world(wi);
      s.pdf = pdf_local(wo, wi);
      s.f = f_local(wo, wi);
      break;
    }
    case Kind::SmoothDielectric: {
      double R = fresnel_dielectric(wo.z, eta_), T = 1 - R;
      if (uc < R / (R + T)) {
        Vec3 wi(-wo.x, -wo.y, wo.z);
        s.wi = to_world(wi);
        s.pdf = R / (R + T);
        s.f = Rgb(float(R / abs_cos(wi)));
      } else {
        Vec3 wi;
        if (!refract(wo, Vec3(0, 0, 1), eta_, &wi)) return std::nullopt;
        double etap = wo.z > 0 ? eta_ : 1 / eta_;
        s.wi = to_world(wi);
        s.pdf = T / (R + T);
        s.f = Rgb(float(T / abs_cos(wi) / (etap * etap)));
      }
      s.delta = true;
      break;
    }
    case Kind::RoughDielectric: {
      Ggx g{alpha_};
      Vec3 wos = wo.z < 0 ? -wo : wo;
      Vec3 wm = g.sample_visible(wos, u);
      double R = fresnel_dielectric(dot(wo, wm), eta_), T = 1 - R;
      Vec3 wi;
      if (uc < R / (R + T)) {
        wi = reflect(wo, wm);
        if (wi.z * wo.z <= 0) return std::nullopt;
      } else {
        if (!refract(wo, wm, eta_, &wi)) return std::nullopt;
        if (wi.z * wo.z > 0 || wi.z == 0) return std::nullopt;
      }
      s.wi = to_world(wi);
      s.pdf = pdf_local(wo, wi);
      s.f = f_local(wo, wi);
      if (s.pdf <= 0) return std::nullopt;
      break;
    }
  }
  // Reject samples that cross the geometric surface the wrong way (shading-normal artefacts).
  bool geo_reflect = dot(wo_world, ng_) * dot(s.wi, ng_) > 0;
  bool sh_reflect = wo.z * dot(s.wi, n_) > 0;
  if (geo_reflect != sh_reflect) return std::nullopt;
  return s;
}

}  // namespace pf::render
