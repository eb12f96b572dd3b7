#pragma once
// BSDFs of the renderer (pbrt-v4 chapter 9-10 conventions): everything is evaluated in the shading
// frame of a hit, directions point away from the surface, f excludes the cosine.
//  - Lambertian (two-sided: it reflects on whichever side the outgoing direction lies)
//  - perfect mirror (delta), tinted by the base colour
//  - GGX (Trowbridge-Reitz) conductor, Schlick Fresnel with F0 = base colour, visible-normal sampling
//  - dielectric: smooth (delta reflection/refraction chosen by Fresnel) or GGX rough (pbrt-v4's
//    DielectricBxDF), radiance scaled by 1/eta^2 on refraction.
#include <optional>
#include "core/vec.h"
#include "render/material.h"

namespace pf::render {

struct BsdfSample {
  Vec3 wi;      // world
  Rgb f;        // BSDF value (for delta lobes: the weight / |cos|, so f |cos| / pdf works with pdf 1)
  double pdf;   // solid angle (1 for delta lobes)
  bool delta;
};

class Bsdf {
 public:
  enum class Kind { Lambertian, Mirror, Conductor, SmoothDielectric, RoughDielectric };
  // ns: shading normal, ng: geometric normal; p and uv for textures.
  Bsdf(const Material& m, const Vec3& p, const Vec3& ns, const Vec3& ng, const Vec2& uv = {});

  Kind kind() const { return kind_; }
  bool is_delta() const { return kind_ == Kind::Mirror || kind_ == Kind::SmoothDielectric; }
  // Non-delta: next-event estimation is worthwhile.
  bool has_smooth_part() const { return !is_delta(); }

  Rgb f(const Vec3& wo, const Vec3& wi) const;
  double pdf(const Vec3& wo, const Vec3& wi) const;
  std::optional<BsdfSample> sample(const Vec3& wo, double uc, Vec2 u) const;

 private:
  Vec3 to_local(const Vec3& v) const { return {dot(v, t_), dot(v, b_), dot(v, n_)}; }
  Vec3 to_world(const Vec3& v) const { return t_ * v.x + b_ * v.y + n_ * v.z; }
  Rgb f_local(const Vec3& wo, const Vec3& wi) const;
  double pdf_local(const Vec3& wo, const Vec3& wi) const;

  Kind kind_;
  Rgb colour_;
  double alpha_ = 0, eta_ = 1.5;
  Vec3 n_, t_, b_, ng_;
};

// Trowbridge-Reitz (GGX) microfacet distribution, isotropic, in the local frame (z = normal).
struct Ggx {
  double alpha;
  double D(const Vec3& wm) const;
  double Lambda(const Vec3& w) const;
  double G1(const Vec3& w) const { return 1 / (1 + Lambda(w)); }
  double G(const Vec3& wo, const Vec3& wi) const { return 1 / (1 + Lambda(wo) + Lambda(wi)); }
  // Visible normal density D_w(wm) = G1(w) / |cos w| D(wm) |w.wm|.
  double D_visible(const Vec3& w, const Vec3& wm) const;
  Vec3 sample_visible(const Vec3& w, Vec2 u) const;  // Heitz 2018
};

double fresnel_dielectric(double cos_i, double eta);

}  // namespace pf::render
