#include "render/scene_registry.h"

#include <fmt/format.h>

#include "core/error.h"
#include "render/scenes.h"

namespace pf::render {

namespace {
std::string checker_room(double half, double ceiling) {
  return fmt::format(
      "closed room x,y in [{0},{1}], floor (=table, albedo 0.5) z=-100, ceiling z={2} (albedo 0.6); four walls "
      "with 2-colour checker textures",
      -half, half, ceiling);
}

BuiltinScene entry(std::string name, std::string summary, void (*build)(Scene*), double room_half,
                   double ceiling, int grid = 7) {
  BuiltinScene s;
  s.name = std::move(name);
  s.summary = std::move(summary);
  s.build = build;
  s.layout.grid_nx = s.layout.grid_ny = grid;
  s.room = checker_room(room_half, ceiling);
  return s;
}

std::vector<BuiltinScene> make_registry() {
  // Every layout: the 500 x 500 mm stage centred at the origin, capture plane z = 0, table z = -100.
  return {
      entry("two_lights", "the Blender data set's layout: two 50 mm squares facing down, a 5 mm sphere",
            build_two_lights_scene, 1200, 1800),
      entry("demo", "the demo's real scene: lights at three heights, a plate with holes over the stage",
            build_demo_scene, 1200, 1800, 5),
      entry("plates", "bench-plan: a 25 mm light over three thin dark plates (large sharp shadows)",
            build_plates_scene, 1200, 1800),
      entry("foliage", "bench-plan: 240 leaves under a 30 mm light (dense dappled shadows)", build_foliage_scene,
            1200, 1800),
      entry("window_room", "issue 11: two 400 mm ceiling panels at 1400 mm, an 800x600 mm window on the +Y wall",
            build_window_room_scene, 1500, 2000),
      entry("wall_lamp", "issue 11: a 220x160 mm lamp on the -X wall turned to the stage", build_wall_lamp_scene,
            1500, 2000),
      entry("ceiling_panels", "issue 11: 600x600, 300x600 and 450x450 mm panels facing down at 1100-1600 mm",
            build_ceiling_panels_scene, 1500, 2000),
      entry("outside_lights", "issue 11: five 60 mm squares at 450 and 700 mm, two outside the stage",
            build_outside_lights_scene, 1500, 2000, 9),
      entry("slanted_panel", "issue 11: a 300x200 mm panel tilted 45 degrees towards the stage",
            build_slanted_panel_scene, 1500, 2000),
      entry("plain_dado", "issue 11: walls plain below 250 mm over the plain floor (no stereo point under the stage)",
            build_plain_dado_scene, 1500, 2000),
      entry("foliage_point", "issue 12: 34 dark leaves at ~300 mm under a 5 mm sphere at 650 mm",
            build_foliage_point_scene, 1500, 2000, 13),
      entry("hard_plate", "issue 12: one hard-edged plate at 280 mm under an 80 mm area light",
            build_hard_plate_scene, 1500, 2000, 9),
      entry("bare_area", "issue 12's null: hard_plate's room and 80 mm area light without the plate",
            build_bare_area_scene, 1500, 2000, 9),
      entry("slanted_pole", "issue 12: a slanted 20 mm pole under a 40 mm light", build_slanted_pole_scene, 1500,
            2000, 9),
  };
}
}  // namespace

const std::vector<BuiltinScene>& builtin_scenes() {
  static const std::vector<BuiltinScene> scenes = make_registry();
  return scenes;
}

const BuiltinScene* find_builtin_scene(const std::string& name) {
  for (const auto& s : builtin_scenes())
    if (s.name == name) return &s;
  return nullptr;
}

std::string builtin_scene_names(const std::string& separator) {
  std::string out;
  for (const auto& s : builtin_scenes()) out += (out.empty() ? "" : separator) + s.name;
  return out;
}

bool is_builtin_source(const std::string& source) { return source.rfind("builtin:", 0) == 0; }

const BuiltinScene& builtin_scene_from_source(const std::string& source) {
  const std::string name = is_builtin_source(source) ? source.substr(8) : source;
  const BuiltinScene* s = find_builtin_scene(name);
  if (!s) throw Error(source + ": unknown built-in scene (" + builtin_scene_names(", ") + ")");
  return *s;
}

}  // namespace pf::render
