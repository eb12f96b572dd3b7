// probefield mesh FIELD.pfield -o room.ply|room.obj: the indirect part's bounding mesh, for MeshLab or
// Blender (PLY with vertex colours; OBJ + MTL with the HDR texture beside it as EXR).
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "indirect/indirect_light.h"
#include "io/pfield.h"

namespace pf::cli {
namespace {

struct MeshArgs {
  std::string field, out;
};

int run_mesh(const MeshArgs& a) {
  PfieldReader rd(a.field);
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

Registrar reg("mesh", "write the indirect part's bounding mesh of a .pfield as PLY or OBJ (+ EXR texture)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<MeshArgs>();
                sub.add_option("field", a->field, "non-uniform field (.pfield)")->required();
                sub.add_option("-o,--output", a->out, "output mesh: .ply (vertex colours) or .obj (+ .mtl, .exr)")
                    ->required();
                return [a] { return run_mesh(*a); };
              });

}  // namespace
}  // namespace pf::cli
