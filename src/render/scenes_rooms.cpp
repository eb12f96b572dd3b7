// Issue 11's scenes: emitters on walls, outside the stage, large and tilted, in a 3 x 3 m room.
// Positions and radiances follow the descriptions; none is chosen for what a field makes of it.
#include <cmath>

#include "render/scenes.h"
#include "render/shapes.h"

namespace pf::render {

void add_room_3m(Scene* s) { add_checker_room(s, Vec3(-1500, -1500, -100), Vec3(1500, 1500, 2000)); }

namespace {

// A one-sided rectangle of width w (along the horizontal u) and height h facing unit n; n must not be
// vertical. u x v = n, so the emitting side is n's.
void add_facing_rect(Scene* s, const Vec3& c, const Vec3& n, double w, double h, const Material& m,
                     const char* name) {
  const Vec3 u = normalize(cross(Vec3(0, 0, 1), n));
  const Vec3 v = cross(n, u);
  s->add_rect(c, u * w, v * h, m, name);
}

// A one-sided rectangle facing -Z: extent sx along x, sy along y (u = +y, v = +x: y x x = -z).
void add_down_panel(Scene* s, const Vec3& c, double sx, double sy, Rgb L, const char* name) {
  s->add_rect(c, Vec3(0, sy, 0), Vec3(sx, 0, 0), Material::emitter(L), name);
}
}  // namespace

void build_window_room_scene(Scene* s) {
  add_room_3m(s);
  add_down_panel(s, Vec3(-450, -350, 1400), 400, 400, Rgb(38, 37, 35), "panel_a");
  add_down_panel(s, Vec3(500, 250, 1400), 400, 400, Rgb(36, 36, 37), "panel_b");
  // 1 mm in front of the +Y wall (y = 1500), 800 wide, 600 tall, facing -Y into the room.
  add_facing_rect(s, Vec3(0, 1499, 600), Vec3(0, -1, 0), 800, 600, Material::emitter(Rgb(15, 17, 20)), "window");
}

void build_wall_lamp_scene(Scene* s) {
  add_room_3m(s);
  const Vec3 c(-1380, 250, 850);
  // A dark bracket from the wall to the lamp's back; the lamp's face turned to the stage centre.
  s->add_box(Vec3(-1500, 240, 840), Vec3(-1392, 260, 860), Material::lambertian(Rgb(0.1f)), "bracket");
  add_facing_rect(s, c, normalize(Vec3(0, 0, 0) - c), 220, 160, Material::emitter(Rgb(160, 140, 110)), "wall_lamp");
}

void build_ceiling_panels_scene(Scene* s) {
  add_room_3m(s);
  add_down_panel(s, Vec3(0, 150, 1300), 600, 600, Rgb(30, 30, 29), "panel_large");
  add_down_panel(s, Vec3(-650, -500, 1100), 300, 600, Rgb(35, 34, 32), "panel_long");
  add_down_panel(s, Vec3(700, -400, 1600), 450, 450, Rgb(32, 32, 34), "panel_high");
}

void build_outside_lights_scene(Scene* s) {
  add_room_3m(s);
  add_down_panel(s, Vec3(-120, 90, 450), 60, 60, Rgb(520, 500, 470), "square_a");
  add_down_panel(s, Vec3(140, -170, 450), 60, 60, Rgb(480, 500, 520), "square_b");
  add_down_panel(s, Vec3(430, 160, 450), 60, 60, Rgb(500, 500, 500), "square_c_outside");
  add_down_panel(s, Vec3(-210, -130, 700), 60, 60, Rgb(560, 540, 500), "square_d");
  add_down_panel(s, Vec3(290, -130, 700), 60, 60, Rgb(520, 520, 560), "square_e_outside");
}

void build_slanted_panel_scene(Scene* s) {
  add_room_3m(s);
  // Normal 45 degrees between +X and -Z: towards the stage and down. u = +y, v = n x u.
  const Vec3 n = normalize(Vec3(1, 0, -1)), u(0, 1, 0);
  s->add_rect(Vec3(-420, 120, 650), u * 300, cross(n, u) * 200, Material::emitter(Rgb(80, 78, 72)), "slanted_panel");
}

void build_plain_dado_scene(Scene* s) {
  add_room_3m(s);
  // A plain dado 2 mm in front of every wall from the floor up to z = 250, so the room's texture
  // (its stereo points) starts 250 mm above the capture plane: nothing textured lies below the
  // probes, and the floor's box face has no point to start from.
  const Material dado = Material::lambertian(Rgb(0.55f));
  s->add_box(Vec3(-1500, -1500, -100), Vec3(-1498, 1500, 250), dado, "dado_-x");
  s->add_box(Vec3(1498, -1500, -100), Vec3(1500, 1500, 250), dado, "dado_+x");
  s->add_box(Vec3(-1500, -1500, -100), Vec3(1500, -1498, 250), dado, "dado_-y");
  s->add_box(Vec3(-1500, 1498, -100), Vec3(1500, 1500, 250), dado, "dado_+y");
  // A ceiling panel lights the walls; two small lights low over the stage make the plain floor's
  // radiance vary over it (lit uniformly, a plain surface looks the same at any depth, and no sweep
  // can place it).
  add_down_panel(s, Vec3(-100, 80, 1400), 300, 300, Rgb(40, 39, 37), "panel");
  add_down_panel(s, Vec3(-120, 90, 450), 60, 60, Rgb(520, 500, 470), "square_a");
  add_down_panel(s, Vec3(210, -130, 650), 60, 60, Rgb(500, 510, 540), "square_b");
}

}  // namespace pf::render
