#pragma once
// Built-in "real" scenes made in code, for tests, benchmarks and the demo. Each is listed with its
// capture layout in render/scene_registry.h (the one list `simulate`, `bench-plan` and tests share);
// every light and occluder a builder adds is recorded in Scene::objects(), which truth.json is
// written from. Units mm, +Z up; the capture plane of every layout is z = 0 and the table (the
// room's floor, albedo 0.5) z = -100.
#include "render/scene.h"

namespace pf::render {

// A closed room [lo, hi] facing inwards: floor albedo 0.5 (the table), ceiling 0.6, and one
// two-colour solid checker (300 mm cells) per wall: white/grey -X, white/red +X, white/blue -Y,
// yellow/green +Y.
void add_checker_room(Scene* scene, const Vec3& lo, const Vec3& hi);
// The checker room of the 3 m scenes: [-1500, 1500] x [-1500, 1500] x [-100, 2000].
void add_room_3m(Scene* scene);

// --- the 2.4 x 2.4 m room (x, y in [-1200, 1200], z in [-100, 1800]) -------------------------------

// The layout of ../shared/data/two_lights (its README): a closed checker-walled room, a table at
// z = -100 (albedo 0.5), two one-sided 50 mm emissive squares facing -Z and a 5 mm emissive sphere.
void build_two_lights_scene(Scene* scene);

// The demo's real scene: lights at several heights, an occluder with holes over the stage, a
// textured room. Stage [-250, 250]^2 at z = 0, table at z = -100.
void build_demo_scene(Scene* scene);

// bench-plan's scenes (issue 6), kept as they were so planning numbers stay comparable.
// A few large sharp shadows: a 25 mm light off the probes' zenith over three thin dark plates.
void build_plates_scene(Scene* scene);
// Dense dappled shadows: 240 leaves (both faces) between a 30 mm light and the stage.
void build_foliage_scene(Scene* scene);

// --- issue 11: emitters of any orientation in a 3 x 3 m room (x, y in [-1500, 1500], z in [-100, 2000])

// Two 400 mm ceiling panels facing down at z = 1400 and an 800 x 600 mm bluish window on the +Y wall.
void build_window_room_scene(Scene* scene);
// A 220 x 160 mm lamp on a bracket on the -X wall, its face turned to the stage centre.
void build_wall_lamp_scene(Scene* scene);
// Three large panels facing down: 600 x 600, 300 x 600 and 450 x 450 mm at three heights.
void build_ceiling_panels_scene(Scene* scene);
// Five 60 mm squares facing down, three at 450 mm and two at 700 mm (500 mm apart), two of them
// outside the stage footprint.
void build_outside_lights_scene(Scene* scene);
// A 300 x 200 mm panel tilted 45 degrees, facing the stage.
void build_slanted_panel_scene(Scene* scene);

// Issue 11's indirect finding (an untextured floor under the stage): the 3 m room with a plain dado
// (albedo 0.55) on every wall from the floor to z = 250, a 300 mm panel facing down at 1400 and two
// 60 mm squares facing down at 450 and 650 mm.
void build_plain_dado_scene(Scene* scene);

// --- issue 12: occluders between the lights and the capture plane (3 x 3 m room) ------------------

// A 5 mm emissive sphere 650 mm above the stage centre; 34 dark leaves at 285-315 mm on six twigs
// of a slanted trunk standing on the table outside the stage.
void build_foliage_point_scene(Scene* scene);
// One hard-edged dark plate (180 x 130 x 4 mm, turned 20 degrees) at z = 280 under an 80 mm area light.
void build_hard_plate_scene(Scene* scene);
// hard_plate without its plate: the same room and 80 mm area light, nothing between it and the
// stage (the null scene of the cross-validated occluder statistic, docs/occluders.md).
void build_bare_area_scene(Scene* scene);
// A slanted 20 mm pole from the table outside the stage up to z = 560, under a 40 mm light.
void build_slanted_pole_scene(Scene* scene);

}  // namespace pf::render
