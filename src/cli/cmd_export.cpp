// probefield export FIELD.pfield --blender DIR | --gltf FILE: a Blender Cycles rig of the field, or its
// geometry as a glTF preview (docs/blender.md).
#include <fmt/format.h>

#include <memory>
#include <optional>

#include "cli/command.h"
#include "core/error.h"
#include "export/blender_rig.h"
#include "export/gltf_preview.h"
#include "field/nonuniform_field.h"
#include "io/manifest.h"

namespace pf::cli {
namespace {

struct ExportArgs {
  std::string field, blender, gltf;
  std::optional<double> scale;
  bool no_indirect = false;
  bool uniform_lights = false;
  double exposure = 0;
  double margin = 0.02;
};

int run_export(const ExportArgs& a) {
  if (a.blender.empty() && a.gltf.empty()) throw Error("export: nothing to write (give --blender DIR or --gltf FILE)");
  PfieldReader rd(a.field);
  PfieldMeta meta = read_pfield_meta(rd);
  DirectLight direct = read_pfield_direct(rd, meta.probes);
  std::optional<IndirectLight> indirect;
  if (!a.no_indirect && rd.has(fourcc("INDR")))
    indirect = IndirectLight::deserialise(rd.chunk(fourcc("INDR")), a.field + ": chunk INDR");
  RigOptions o;
  auto mm = units_to_mm(meta.units);
  if (!mm) throw Error(a.field + ": unknown capture units \"" + meta.units + "\" (give --scale)");
  o.scale = a.scale ? *a.scale : *mm / 1000.0;
  o.indirect = !a.no_indirect;
  o.exposure_stops = a.exposure;
  o.mesh_margin = a.margin;
  o.variation = !a.uniform_lights;
  o.source = std::filesystem::absolute(a.field).string();
  if (!a.gltf.empty()) {
    write_gltf_preview(a.gltf, direct, indirect ? &*indirect : nullptr, o);
    fmt::print("gltf        {} (preview: lights emissive, room tone-mapped)\n", a.gltf);
  }
  if (a.blender.empty()) return 0;
  RigSummary s = write_blender_rig(a.blender, direct, indirect ? &*indirect : nullptr, o);
  fmt::print("rig         {}/probefield_rig.py (blender -b SCENE.blend -P {}/probefield_rig.py)\n", a.blender, a.blender);
  fmt::print("lights      {} emitters{}; room {}\n", s.emitters, o.variation ? " (radiance per vertex x direction texture)" : " (uniform)",
             indirect && o.indirect ? fmt::format("{} triangles", s.room_triangles) : std::string("none"));
  if (s.occluder_triangles) fmt::print("occluders   {} triangles (shadows only)\n", s.occluder_triangles);
  fmt::print("scale       {:g} Blender units per {}\n", o.scale, meta.units);
  return 0;
}

Registrar register_export("export", "write a field as a Blender Cycles rig (--blender DIR: probefield_rig.py, rig.json, room.exr) or a glTF preview (--gltf FILE)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<ExportArgs>();
                sub.add_option("field", a->field, "non-uniform field (.pfield)")->required();
                sub.add_option("--blender", a->blender, "folder for probefield_rig.py and its assets");
                sub.add_option("--gltf", a->gltf, "glTF preview of the same geometry (.gltf or .glb)");
                sub.add_option("--scale", a->scale, "capture units to Blender units (default: the manifest's units to metres)");
                sub.add_flag("--no-indirect", a->no_indirect, "lights only: no room mesh");
                sub.add_flag("--uniform-lights", a->uniform_lights,
                             "one uniform radiance per light (default: a radiance per vertex times a direction texture)");
                sub.add_option("--exposure", a->exposure, "every emission times 2^STOPS (default 0)");
                sub.add_option("--mesh-margin", a->margin, "outward push of the room mesh about its centre, relative (default 0.02)")
                    ->check(CLI::Range(0.0, 0.5));
                return [a] { return run_export(*a); };
              });

}  // namespace
}  // namespace pf::cli
