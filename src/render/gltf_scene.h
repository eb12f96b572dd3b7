#pragma once
// glTF 2.0 scenes (tinygltf): triangle meshes under node transforms, metallic-roughness materials
// (base colour factor and texture, metallic, roughness, emissive x KHR_materials_emissive_strength,
// KHR_materials_transmission, KHR_materials_ior), and the first perspective camera.
// glTF is metres and Y-up; the world is +Z up: world (x, y, z) = scale * glTF (x, -z, y), with scale
// = 1000 / (mm per world unit), so the scene lands in the capture's units.
// Nodes whose name starts with "occluder" are listed as occluders in truth.json; every emissive
// primitive is listed as a light (type "mesh", its bounding box).
#include <filesystem>
#include <map>
#include <string>
#include <optional>
#include "render/camera.h"
#include "render/scene.h"

namespace pf::render {

struct GltfCamera {
  Vec3 position, forward, up;  // world
  double yfov = 0.7;           // radians
  double aspect = 0;           // width / height, 0 when the file gives none
  PerspectiveCamera make(int width, int height) const {
    return PerspectiveCamera(position, forward, up, yfov, width, height);
  }
};

struct GltfScene {
  std::optional<GltfCamera> camera;
  int meshes = 0, triangles = 0;
};

// Adds the file's default scene to `scene` (not committed). Throws pf::Error naming the file.
GltfScene load_gltf(const std::filesystem::path& path, Scene* scene, double mm_per_unit = 1.0);
// The same from memory (the fuzz target): `files` maps the URIs the file refers to (buffers, images)
// to their bytes; nothing is read from or written to disk. `name` stands for the file in errors.
GltfScene load_gltf_memory(const std::string& bytes, bool binary, const std::string& name,
                           const std::map<std::string, std::string>& files, Scene* scene, double mm_per_unit = 1.0);

}  // namespace pf::render
