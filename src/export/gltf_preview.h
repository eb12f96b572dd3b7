#pragma once
// `probefield export FIELD.pfield --gltf FILE.gltf|.glb`: the rig's geometry for glTF viewers, a
// preview (glTF has no HDR textures): each light as its emitter polygon with an emissive material
// (emissiveFactor the colour, KHR_materials_emissive_strength the peak radiance x 2^exposure), and
// the room mesh facing inward, unlit (KHR_materials_unlit), with the field's texture tone-mapped to
// an sRGB PNG (its 99th-percentile luminance x 2^exposure at white) through per-corner equirect UVs
// around the mesh centre (corners of a triangle across the seam wrap past u = 1).
#include <filesystem>

#include "direct/direct_light.h"
#include "export/blender_rig.h"
#include "indirect/indirect_light.h"

namespace pf {

void write_gltf_preview(const std::filesystem::path& path, const DirectLight& direct, const IndirectLight* indirect,
                        const RigOptions& opts);

}  // namespace pf
