#include "render/scene_source.h"

#include "core/error.h"
#include "render/scene_registry.h"

namespace pf::render {

std::optional<GltfCamera> load_scene_source(const std::string& source, Scene* scene, double mm_per_unit) {
  if (is_builtin_source(source)) {
    const BuiltinScene& b = builtin_scene_from_source(source);
    if (mm_per_unit != 1.0) throw Error(source + ": built-in scenes are in mm; use a capture in mm");
    b.build(scene);
    return std::nullopt;
  }
  return load_gltf(source, scene, mm_per_unit).camera;
}

}  // namespace pf::render
