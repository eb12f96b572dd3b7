#include "render/scene_source.h"

#include "core/error.h"
#include "render/scenes.h"

namespace pf::render {

std::optional<GltfCamera> load_scene_source(const std::string& source, Scene* scene, double mm_per_unit) {
  const std::string prefix = "builtin:";
  if (source.rfind(prefix, 0) == 0) {
    std::string name = source.substr(prefix.size());
    if (mm_per_unit != 1.0) throw Error(source + ": built-in scenes are in mm; use a capture in mm");
    if (name == "two_lights") build_two_lights_scene(scene);
    else if (name == "demo") build_demo_scene(scene);
    else throw Error(source + ": unknown built-in scene (builtin:two_lights, builtin:demo)");
    return std::nullopt;
  }
  return load_gltf(source, scene, mm_per_unit).camera;
}

}  // namespace pf::render
