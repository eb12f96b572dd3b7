// Issue 12's scenes: occluders between the lights and the capture plane, in a 3 x 3 m room lit only
// by the named light. Every occluder is listed in truth.json ("occluders", type mesh or box).
#include <cmath>
#include <string>
#include <vector>

#include "core/rng.h"
#include "render/scenes.h"
#include "render/shapes.h"

namespace pf::render {


// Like issue 12's bonsai: leaves of albedo ~0.04, ellipses with semi-axes 10-25 mm tilted up to 25
// degrees, centres at 285-315 mm, clustered at the ends of six twigs; the trunk slants from the table
// outside the stage to the twigs. The canopy lies within about 150 mm of the light's axis, so its
// shadows (magnified 650 / 350 ~ 1.9x on the capture plane) fall on the stage.
void build_foliage_point_scene(Scene* s) {
  add_room_3m(s);
  s->add_sphere(Vec3(0, 0, 650), 5, Material::emitter(Rgb(15000, 14000, 12500), true), "point", 32);
  const Material wood = Material::lambertian(Rgb(0.10f, 0.07f, 0.05f));
  const Material leaf = Material::lambertian(Rgb(0.035f, 0.05f, 0.03f));
  const Vec3 top(60, -50, 270);
  add_mesh_object(s, cylinder_mesh(Vec3(430, -390, -100), top, 9, 10), wood, "trunk", true);
  Rng rng(12, 2026);
  std::vector<Vec3> ends;
  for (int k = 0; k < 6; ++k) {
    const double a = 2 * kPi * (k + 0.3 * rng.uniform()) / 6, r = 60 + 50 * rng.uniform();
    ends.emplace_back(r * std::cos(a), r * std::sin(a), 292 + 10 * rng.uniform());
    add_mesh_object(s, cylinder_mesh(top, ends.back(), 1.5, 6), wood, "twig_" + std::to_string(k), true);
  }
  for (int i = 0; i < 34; ++i) {
    const Vec3& e = ends[i % ends.size()];
    const double rr = 55 * std::sqrt(rng.uniform()), ra = 2 * kPi * rng.uniform();
    const Vec3 c(e.x + rr * std::cos(ra), e.y + rr * std::sin(ra), 285 + 30 * rng.uniform());
    const double sa = 10 + 15 * rng.uniform(), sb = 10 + 15 * rng.uniform();
    const Vec2 un = uniform2(rng);
    const Vec3 n = tilted(Vec3(0, 0, 1), (25 * kPi / 180) * un.x, 2 * kPi * un.y);
    Vec3 t, b;
    coordinate_system(n, &t, &b);
    const double spin = 2 * kPi * rng.uniform();
    const Vec3 ax = t * std::cos(spin) + b * std::sin(spin), bx = cross(n, ax);
    add_mesh_object(s, ellipse_mesh(c, ax * sa, bx * sb, 16), leaf, "leaf_" + std::to_string(i), true);
  }
}

void build_bare_area_scene(Scene* s) {
  add_room_3m(s);
  s->add_rect(Vec3(-60, 40, 750), Vec3(0, 80, 0), Vec3(80, 0, 0), Material::emitter(Rgb(420, 410, 390)), "area");
}

void build_hard_plate_scene(Scene* s) {
  build_bare_area_scene(s);
  const double a = 20 * kPi / 180;
  const Vec3 ex(std::cos(a), std::sin(a), 0), ey(-std::sin(a), std::cos(a), 0), ez(0, 0, 1);
  add_mesh_object(s, oriented_box_mesh(Vec3(40, -30, 282), ex, ey, ez, Vec3(90, 65, 2)),
                  Material::lambertian(Rgb(0.15f)), "plate", true);
}

void build_slanted_pole_scene(Scene* s) {
  add_room_3m(s);
  s->add_rect(Vec3(60, 110, 780), Vec3(0, 40, 0), Vec3(40, 0, 0), Material::emitter(Rgb(1500, 1450, 1350)), "lamp");
  add_mesh_object(s, cylinder_mesh(Vec3(-470, -330, -100), Vec3(230, 190, 560), 10, 12),
                  Material::lambertian(Rgb(0.3f)), "pole", true);
}

}  // namespace pf::render
