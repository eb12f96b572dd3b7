// probefield mesh FIELD.pfield -o room.ply|room.obj: the indirect part's bounding mesh, for MeshLab or
// Blender (PLY with vertex colours; OBJ + MTL with the HDR texture beside it as EXR).
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "indirect/indirect_light.h"
#include "field/nonuniform_field.h"
#include "io/pfield.h"
#include "occluders/occluder_mesh.h"

namespace pf::cli {
namespace {

struct MeshArgs {
  std::string field, out;
  bool occluders = false;
};

// --occluders: the opacity layers of issue 12 (occluders/occluder_mesh.h).
int run_occluders(const MeshArgs& a, const PfieldReader& rd) {
  PfieldMeta meta = read_pfield_meta(rd);
  DirectLight d = read_pfield_direct(rd, meta.probes);
  if (!d.occluders() || d.occluders()->empty())
    throw Error(a.field + ": holds no occluders (built with --no-occluders, or none were found): nothing to write");
  write_occluders(*d.occluders(), d.plane(), a.out);
  const auto tri = occluder_triangles(*d.occluders(), d.plane());
  fmt::print("occluders   {} ({} layer(s); {} triangles over the opaque cells)\n", a.out, d.occluders()->layers.size(),
             tri.triangles.size());
  for (const auto& l : d.occluders()->layers)
    fmt::print("            cluster {}: height {:.4g}, {}x{} cells of {:.3g}, consensus {:.3f}\n", l.cluster, l.height,
               l.nx, l.ny, l.cell, l.consensus);
  return 0;
}

int run_mesh(const MeshArgs& a) {
  PfieldReader rd(a.field);
  if (a.occluders) return run_occluders(a, rd);
  if (!rd.has(fourcc("INDR")))
    throw Error(a.field + ": holds no indirect part (built with --no-indirect?): no mesh to write");
  IndirectLight light = IndirectLight::deserialise(rd.chunk(fourcc("INDR")), a.field + ": chunk INDR");
  write_mesh(light, a.out);
  fmt::print("mesh        {} ({})\n", a.out, mesh_kind_name(light.kind()));
  fmt::print("geometry    {} vertices, {} triangles, centre ({:.4g}, {:.4g}, {:.4g})\n", light.mesh().vertices.size(),
             light.mesh().triangles.size(), light.centre().x, light.centre().y, light.centre().z);
  fmt::print("texture     {}x{} equirect around the centre\n", light.texture().width, light.texture().height);
  fmt::print("built       {}\n", light.mesh_report());
  return 0;
}

Registrar register_mesh("mesh", "write the indirect part's bounding mesh of a .pfield as PLY or OBJ (+ EXR texture); --occluders: the occluder layers",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<MeshArgs>();
                sub.add_option("field", a->field, "non-uniform field (.pfield)")->required();
                sub.add_option("-o,--output", a->out, "output mesh: .ply (vertex colours) or .obj (+ .mtl, .exr)")
                    ->required();
                sub.add_flag("--occluders", a->occluders,
                             "write the occluder layers instead: .ply (triangles of the opaque cells) or .obj (one "
                             "quad per layer with its opacity as an EXR alpha texture)");
                return [a] { return run_mesh(*a); };
              });

}  // namespace
}  // namespace pf::cli
