#pragma once
// Surface materials of the renderer. One struct covers the scene builder's materials and glTF's
// metallic-roughness model; bsdf.h turns it into a BSDF at a hit point:
//  - metallic >= 0.5: a conductor; roughness 0 is a perfect mirror, else GGX with Schlick F0 = colour.
//  - transmission >= 0.5: a dielectric of index ior; roughness 0 is smooth glass, else GGX.
//  - otherwise Lambertian with the albedo (constant or a procedural checker).
// Emission is radiance, one-sided (front = geometric normal side) unless two_sided_emission.
#include <cmath>
#include <memory>
#include <vector>
#include "core/vec.h"

namespace pf::render {

// A solid (3D) checker: cells of `cell` world units, alternating colour_a / colour_b. Solid rather
// than UV-mapped so every mesh the builder makes (boxes, rooms) gets it without texture coordinates.
struct CheckerTexture {
  Rgb colour_a, colour_b;
  double cell = 100;
  Rgb eval(const Vec3& p) const {
    long ix = static_cast<long>(std::floor(p.x / cell));
    long iy = static_cast<long>(std::floor(p.y / cell));
    long iz = static_cast<long>(std::floor(p.z / cell));
    return ((ix + iy + iz) & 1) ? colour_b : colour_a;
  }
};

// A colour image (linear RGB, e.g. a glTF base-colour texture after sRGB decoding), looked up
// bilinearly with repeat wrapping; v = 0 is the image's top row, as glTF's texture coordinates.
struct ImageTexture {
  int width = 0, height = 0;
  std::vector<Rgb> texels;  // row-major, row 0 at the top
  Rgb eval(const Vec2& uv) const {
    if (width == 0 || height == 0) return Rgb(1.f);
    double x = uv.x * width - 0.5, y = uv.y * height - 0.5;
    double fx = std::floor(x), fy = std::floor(y);
    float tx = float(x - fx), ty = float(y - fy);
    auto at = [&](long c, long r) {
      c = ((c % width) + width) % width;
      r = ((r % height) + height) % height;
      return texels[static_cast<size_t>(r) * width + c];
    };
    long c0 = static_cast<long>(fx), r0 = static_cast<long>(fy);
    return (at(c0, r0) * (1 - tx) + at(c0 + 1, r0) * tx) * (1 - ty) +
           (at(c0, r0 + 1) * (1 - tx) + at(c0 + 1, r0 + 1) * tx) * ty;
  }
};

struct Material {
  Rgb base_colour{0.8f};
  std::shared_ptr<const CheckerTexture> checker;  // overrides base_colour when set
  std::shared_ptr<const ImageTexture> texture;    // multiplies base_colour (by the hit's uv)
  double metallic = 0;
  double roughness = 1;
  double transmission = 0;
  double ior = 1.5;
  Rgb emission{0.f};
  bool two_sided_emission = false;

  bool emissive() const { return !emission.is_black(); }
  Rgb albedo(const Vec3& p, const Vec2& uv = {}) const {
    if (checker) return checker->eval(p);
    return texture ? base_colour * texture->eval(uv) : base_colour;
  }

  static Material lambertian(Rgb albedo) {
    Material m;
    m.base_colour = albedo;
    return m;
  }
  static Material checkered(Rgb a, Rgb b, double cell) {
    Material m;
    m.checker = std::make_shared<CheckerTexture>(CheckerTexture{a, b, cell});
    return m;
  }
  static Material mirror(Rgb reflectance = Rgb(1.f)) {
    Material m;
    m.base_colour = reflectance;
    m.metallic = 1;
    m.roughness = 0;
    return m;
  }
  static Material conductor(Rgb f0, double roughness) {
    Material m = mirror(f0);
    m.roughness = roughness;
    return m;
  }
  static Material dielectric(double ior, double roughness = 0) {
    Material m;
    m.base_colour = Rgb(1.f);
    m.transmission = 1;
    m.ior = ior;
    m.roughness = roughness;
    return m;
  }
  // An emitter; its surface also reflects diffusely with `albedo` (a lamp's housing).
  static Material emitter(Rgb radiance, bool two_sided = false, Rgb albedo = Rgb(0.02f)) {
    Material m;
    m.base_colour = albedo;
    m.emission = radiance;
    m.two_sided_emission = two_sided;
    return m;
  }
};

}  // namespace pf::render
