#pragma once
// Opens the scene argument of the CLI: a glTF file, or "builtin:NAME" for the scenes made in code
// (render/scene_registry.h lists them).
#include <optional>
#include <string>
#include "render/gltf_scene.h"
#include "render/scene.h"

namespace pf::render {

// Adds the scene to `scene` in units of mm_per_unit; returns the glTF camera when the file has one.
std::optional<GltfCamera> load_scene_source(const std::string& source, Scene* scene, double mm_per_unit = 1.0);

}  // namespace pf::render
