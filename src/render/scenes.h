#pragma once
// Built-in "real" scenes made in code, for tests, benchmarks and the demo.
#include "render/scene.h"

namespace pf::render {

// The layout of ../shared/data/two_lights (its README): a closed checker-walled room, a table at
// z = -100 (albedo 0.5), two one-sided 50 mm emissive squares facing -Z and a 5 mm emissive sphere.
void build_two_lights_scene(Scene* scene);

// The demo's real scene: lights at several heights, an occluder with holes over the stage, a
// textured room. Stage [-250, 250]^2 at z = 0, table at z = -100.
void build_demo_scene(Scene* scene);

}  // namespace pf::render
