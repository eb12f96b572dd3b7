#include "render/scenes.h"

#include <cmath>
#include <string>

#include "core/rng.h"

namespace pf::render {

void add_checker_room(Scene* s, const Vec3& lo, const Vec3& hi) {
  Material floor = Material::lambertian(Rgb(0.5f));
  Material ceiling = Material::lambertian(Rgb(0.6f));
  // One two-colour checker per wall (white with grey, red, blue, green), 300 mm cells, roughly the
  // walls of the Blender data sets as their probes show them.
  const Rgb white(0.8f);
  std::array<Material, 4> walls{Material::checkered(white, Rgb(0.2f), 300),                    // -X
                                Material::checkered(white, Rgb(0.75f, 0.25f, 0.2f), 300),     // +X
                                Material::checkered(white, Rgb(0.2f, 0.35f, 0.7f), 300),      // -Y
                                Material::checkered(Rgb(0.8f, 0.8f, 0.5f), Rgb(0.3f, 0.55f, 0.25f), 300)};  // +Y
  s->add_room(lo, hi, floor, ceiling, walls);
}

namespace {
void add_standard_room(Scene* s) { add_checker_room(s, Vec3(-1200, -1200, -100), Vec3(1200, 1200, 1800)); }
// A one-sided square light of edge `size` facing -Z.
void add_down_light(Scene* s, const Vec3& c, double size, Rgb L, const char* name) {
  s->add_rect(c, Vec3(0, size, 0), Vec3(size, 0, 0), Material::emitter(L), name);
}

// A thin plate at height z whose shadow from a small light at L falls on the rectangle
// [tx0, tx1] x [ty0, ty1] of the stage (z = 0): P = L + (T - L) (L.z - z) / L.z.
void add_plate_for_shadow(Scene* s, const Vec3& L, double tx0, double tx1, double ty0, double ty1, double z,
                          const Material& m, const std::string& name) {
  const double k = (L.z - z) / L.z;
  Vec3 lo(L.x + (tx0 - L.x) * k, L.y + (ty0 - L.y) * k, z), hi(L.x + (tx1 - L.x) * k, L.y + (ty1 - L.y) * k, z + 4);
  s->add_box(lo, hi, m, name);
  s->mark_occluder();
}
}  // namespace

void build_two_lights_scene(Scene* s) {
  add_standard_room(s);
  add_down_light(s, Vec3(-150, 100, 400), 50, Rgb(600, 560, 500), "area_low");
  add_down_light(s, Vec3(200, -120, 600), 50, Rgb(450, 500, 600), "area_high");
  s->add_sphere(Vec3(60, 220, 500), 5, Material::emitter(Rgb(15000, 14000, 12000), true), "point", 32);
}

void build_demo_scene(Scene* s) {
  add_standard_room(s);
  // Lights at several heights, so no single distant environment explains them.
  add_down_light(s, Vec3(-180, 120, 300), 60, Rgb(400, 380, 340), "lamp_low");
  add_down_light(s, Vec3(220, -60, 700), 80, Rgb(300, 320, 380), "lamp_high");
  s->add_sphere(Vec3(40, -200, 450), 6, Material::emitter(Rgb(9000, 8500, 7000), true), "bulb", 32);
  // An occluder over part of the stage: a thin dark plate at z = 200 with two square holes, made
  // of four slabs around the holes (boxes keep it closed for the BVH and for shadows).
  Material plate = Material::lambertian(Rgb(0.2f));
  const double z0 = 195, z1 = 205;
  // Plate spans x in [-300, 0], y in [-50, 300]; holes at x in [-250,-170] and [-120,-40], y in [60,160].
  s->add_box(Vec3(-300, -50, z0), Vec3(0, 60, z1), plate, "plate_south");
  s->mark_occluder();
  s->add_box(Vec3(-300, 160, z0), Vec3(0, 300, z1), plate, "plate_north");
  s->mark_occluder();
  s->add_box(Vec3(-300, 60, z0), Vec3(-250, 160, z1), plate, "plate_west");
  s->mark_occluder();
  s->add_box(Vec3(-170, 60, z0), Vec3(-120, 160, z1), plate, "plate_mid");
  s->mark_occluder();
  s->add_box(Vec3(-40, 60, z0), Vec3(0, 160, z1), plate, "plate_east");
  s->mark_occluder();
}

// Moved from cli/cmd_bench_plan.cpp unchanged (its add_room was this file's add_standard_room).
void build_plates_scene(Scene* s) {
  add_standard_room(s);
  const Vec3 L(-380, -260, 650);
  s->add_rect(L, Vec3(0, 25, 0), Vec3(25, 0, 0), Material::emitter(Rgb(6000, 5800, 5400)), "lamp");
  Material plate = Material::lambertian(Rgb(0.15f));
  add_plate_for_shadow(s, L, -200, -40, -190, -60, 240, plate, "plate_a");
  add_plate_for_shadow(s, L, 60, 210, 40, 140, 300, plate, "plate_b");
  add_plate_for_shadow(s, L, -170, -60, 70, 220, 180, plate, "plate_c");
}

// Moved from cli/cmd_bench_plan.cpp unchanged: leaves placed so that their shadows cover the stage
// (sample the shadow point, lift it towards the light).
void build_foliage_scene(Scene* s) {
  add_standard_room(s);
  const Vec3 L(320, 240, 750);
  s->add_rect(L, Vec3(0, 30, 0), Vec3(30, 0, 0), Material::emitter(Rgb(6000, 5900, 5200)), "sun");
  Material leaf = Material::lambertian(Rgb(0.12f, 0.3f, 0.1f));
  Rng rng(7, 42);
  for (int i = 0; i < 240; ++i) {
    const double z = 200 + 200 * rng.uniform(), k = (L.z - z) / L.z;
    const Vec2 ut = uniform2(rng);
    Vec3 t(-300 + 600 * ut.x, -300 + 600 * ut.y, 0);
    Vec3 c(L.x + (t.x - L.x) * k, L.y + (t.y - L.y) * k, z);
    double a = 10 + 18 * rng.uniform(), b = 10 + 18 * rng.uniform();
    double phi = 2 * M_PI * rng.uniform(), tilt = 0.6 * (rng.uniform() - 0.5);
    Vec3 u(a * std::cos(phi), a * std::sin(phi), a * tilt);
    Vec3 v(-b * std::sin(phi), b * std::cos(phi), 0);
    s->add_rect(c, u, v, leaf, "leaf");
    s->add_rect(c, v, u, leaf, "leaf_back");  // both faces, so light never passes a leaf
  }
}

}  // namespace pf::render
