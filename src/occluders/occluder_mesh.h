#pragma once
// Exports the occluder layers (direct/occluder_layer.h) for `probefield mesh --occluders`, MeshLab,
// Blender and the viewer: the opaque cells as triangles (PLY; each row's runs of cells with
// transmittance below 1/2 merged into one quad), or every layer as one quad with its opacity as an
// alpha texture (OBJ + MTL + one EXR per layer, `map_d`).
#include <array>
#include <filesystem>
#include <vector>

#include "direct/occluder_layer.h"

namespace pf {

struct OccluderTriangles {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

OccluderTriangles occluder_triangles(const OccluderSet& occluders, const CapturePlane& plane);
// .ply or .obj by extension (anything else is an error); written atomically.
void write_occluders(const OccluderSet& occluders, const CapturePlane& plane, const std::filesystem::path& out);

}  // namespace pf
