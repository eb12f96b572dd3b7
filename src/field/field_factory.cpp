#include "field/field_factory.h"

#include "core/error.h"
#include "field/nonuniform_field.h"
#include "field/probe_fields.h"
#include "io/pfield.h"

namespace pf {
namespace fs = std::filesystem;

bool is_pfield_path(const fs::path& source) { return source.extension() == ".pfield"; }

std::string default_field_for(const fs::path& source) {
  return is_pfield_path(source) ? "nonuniform" : "uniform";
}

std::unique_ptr<IlluminationField> make_capture_field(std::shared_ptr<const Capture> capture,
                                                      const FieldRequest& request) {
  const std::string& f = request.field;
  if (f == "single") return std::make_unique<SingleProbeField>(capture, request.probe_id);
  if (f == "nearest") return std::make_unique<NearestProbeField>(capture);
  if (f == "uniform" || f.empty()) return std::make_unique<UniformLightField>(capture);
  if (f == "nonuniform")
    throw Error("field nonuniform needs a .pfield (run probefield build on the manifest first)");
  throw Error("unknown field \"" + f + "\" (expected single, nearest, uniform or nonuniform)");
}

OpenedField open_field(const fs::path& source, const FieldRequest& request) {
  OpenedField out;
  if (is_pfield_path(source)) {
    // A .pfield is the non-uniform field by default; the baselines load the capture it records.
    PfieldReader rd(source);
    PfieldMeta meta = read_pfield_meta(rd);
    const bool nonuniform = request.field.empty() || request.field == "nonuniform";
    auto cap = load_pfield_capture(rd, meta, request.probe_images || !nonuniform || !rd.has(fourcc("INDR")));
    out.units = meta.units;
    if (nonuniform) out.field = open_nonuniform_field(rd, meta, cap);
    else out.field = make_capture_field(cap, request);
    out.capture = std::move(cap);
    return out;
  }
  auto cap = std::make_shared<Capture>(load_capture(source));
  out.units = cap->manifest.units;
  out.field = make_capture_field(cap, request);
  out.capture = std::move(cap);
  return out;
}

}  // namespace pf
