#pragma once
// `probefield export FIELD.pfield --blender DIR`: a Cycles rig of a field (docs/blender.md).
// DIR/probefield_rig.py (run inside Blender) builds, from DIR/rig.json and DIR/room.exr, a collection
// "probefield" in the capture's world frame in Blender units:
//  - each direct cluster as its extent polygon emitting toward the probes' side, its back
//    transparent: a radiance per vertex of the subdivided polygon times a direction factor looked up
//    where the ray from the light meets the capture plane (export/emitter_variation.h), scaled to
//    the cluster's measured power (export/emitter_fit.h); with `variation` off, one uniform radiance;
//  - the indirect part's bounding mesh, emitting inward the HDR texture the field reads (looked up,
//    as the field does, along the direction from the mesh's centre), emission only, back faces
//    transparent, invisible to shadow rays (the field never lets the room block its direct light),
//    pushed outward about its centre by `mesh_margin` so that a user's ground lying on the
//    reconstructed floor is in front of it (the texture, a function of direction from the centre,
//    is unchanged by that push);
//  - the occluder layers (issue 12) as the triangles of their opaque cells, visible to shadow rays
//    only: they cast the shadows the field's layers hold, and the emitters are as bright as the
//    unoccluded light (export/emitter_fit.h);
//  - a black World, set as the scene's.
// rig.json, room.exr and the lights' direction textures are written first, the script last, each
// atomically.
#include <filesystem>
#include <string>

#include "direct/direct_light.h"
#include "indirect/indirect_light.h"

namespace pf {

struct RigOptions {
  double scale = 0.001;        // capture units to Blender units (default: mm to metres)
  bool indirect = true;        // false: the lights only
  double exposure_stops = 0;   // every emission times 2^stops
  double mesh_margin = 0.02;   // relative outward push of the bounding mesh
  bool variation = true;       // false: one uniform radiance per light (export/emitter_variation.h)
  std::string source;          // the .pfield, recorded in rig.json
};

struct RigSummary {
  int emitters = 0;
  size_t room_triangles = 0;
  size_t occluder_triangles = 0;
};

// indirect may be null (a field built without the indirect part, or --no-indirect).
RigSummary write_blender_rig(const std::filesystem::path& dir, const DirectLight& direct, const IndirectLight* indirect,
                             const RigOptions& opts);

}  // namespace pf
