#include "render/scenes.h"

namespace pf::render {

namespace {
void add_standard_room(Scene* s) {
  Material floor = Material::lambertian(Rgb(0.5f));
  Material ceiling = Material::lambertian(Rgb(0.6f));
  // One two-colour checker per wall (white with grey, red, blue, green), 300 mm cells, roughly the
  // walls of the Blender data sets as their probes show them.
  const Rgb white(0.8f);
  std::array<Material, 4> walls{Material::checkered(white, Rgb(0.2f), 300),                    // -X
                                Material::checkered(white, Rgb(0.75f, 0.25f, 0.2f), 300),     // +X
                                Material::checkered(white, Rgb(0.2f, 0.35f, 0.7f), 300),      // -Y
                                Material::checkered(Rgb(0.8f, 0.8f, 0.5f), Rgb(0.3f, 0.55f, 0.25f), 300)};  // +Y
  s->add_room(Vec3(-1200, -1200, -100), Vec3(1200, 1200, 1800), floor, ceiling, walls);
}
// A one-sided square light of edge `size` facing -Z.
void add_down_light(Scene* s, const Vec3& c, double size, Rgb L, const char* name) {
  s->add_rect(c, Vec3(0, size, 0), Vec3(size, 0, 0), Material::emitter(L), name);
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

}  // namespace pf::render
