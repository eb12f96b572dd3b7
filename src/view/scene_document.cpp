#include "view/scene_document.h"

#include "occluders/occluder_mesh.h"

#include <algorithm>

#include "eval/report.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "indirect/indirect_light.h"
#include "indirect/mesh_texture.h"
#include "io/pfield.h"

namespace pf {
using json = nlohmann::json;

namespace {
json vec(const Vec3& v) { return json::array({v.x, v.y, v.z}); }

json probe_list(const std::vector<ProbeEntry>& entries) {
  json out = json::array();
  for (const auto& e : entries) out.push_back({{"id", e.id}, {"position", vec(e.position)}});
  return out;
}

json lights_json(const DirectLight& direct, const std::string& units) {
  json lights = json::parse(lights_document(direct, units).dump())["lights"];
  std::vector<const DirectCluster*> order = clusters_by_power(direct);  // the document's order
  const CapturePlane& plane = direct.plane();
  for (size_t i = 0; i < order.size(); ++i) {
    const DirectCluster& c = *order[i];
    json samples = json::array();
    for (const Vec2& q : c.points) {
      Vec3 p = plane.from_plane(q, c.height);
      samples.push_back(json::array({p.x, p.y, p.z}));
    }
    lights[i]["height"] = c.height;
    lights[i]["probes"] = c.probes_seeing;
    lights[i]["luminance"] = luminance(c.power);
    lights[i]["samples"] = std::move(samples);
  }
  return lights;
}

json mesh_json(const IndirectLight& il) {
  json verts = json::array(), tris = json::array();
  for (const Vec3& v : il.mesh().vertices) verts.push_back(v.x), verts.push_back(v.y), verts.push_back(v.z);
  for (const auto& t : il.mesh().triangles) tris.push_back(t[0]), tris.push_back(t[1]), tris.push_back(t[2]);
  const Image& tex = il.texture();
  return {{"kind", mesh_kind_name(il.kind())},
          {"centre", vec(il.centre())},
          {"vertices", std::move(verts)},
          {"triangles", std::move(tris)},
          {"texture", {{"width", tex.width}, {"height", tex.height}, {"rgb9e5", rgb9e5_base64(tex)}}},
          {"exposure", std::log2(auto_exposure(tex, 0.25f))}};
}
}  // namespace

CapturePlaneStage stage_of(const Capture& capture) {
  CapturePlaneStage s{1e300, -1e300, 1e300, -1e300};
  for (const auto& p : capture.probes) {
    Vec2 q = capture.plane.to_plane(p.position);
    s.u0 = std::min(s.u0, q.x), s.u1 = std::max(s.u1, q.x);
    s.v0 = std::min(s.v0, q.y), s.v1 = std::max(s.v1, q.y);
  }
  if (capture.probes.empty()) s = {};
  return s;
}

void rgb9e5_bytes(const Image& img, unsigned char* out) {
  for (size_t i = 0; i < img.size(); ++i) {
    uint32_t w = encode_rgb9e5(img.pixels[i]);
    for (int k = 0; k < 4; ++k) out[i * 4 + k] = static_cast<unsigned char>(w >> (8 * k));
  }
}

std::string rgb9e5_base64(const Image& img) {
  std::vector<unsigned char> bytes(img.size() * 4);
  rgb9e5_bytes(img, bytes.data());
  return base64_encode(bytes.data(), bytes.size());
}

// One entry for all layers: the triangles of their opaque cells (occluders/occluder_mesh.h).
json occluders_json(const DirectLight& direct) {
  OccluderTriangles t = occluder_triangles(*direct.occluders(), direct.plane());
  json v = json::array(), tri = json::array();
  for (const Vec3& p : t.vertices) v.insert(v.end(), {p.x, p.y, p.z});
  for (const auto& f : t.triangles) tri.insert(tri.end(), {f[0], f[1], f[2]});
  return json::array({{{"name", "occluder layers"}, {"vertices", v}, {"triangles", tri}}});
}

json scene_document(const std::filesystem::path& source, const Capture& capture, const Manifest* heldout) {
  const CapturePlane& pl = capture.plane;
  const CapturePlaneStage st = stage_of(capture);
  json doc = {{"units", capture.manifest.units},
              {"source", source.filename().string()},
              {"plane", {{"origin", vec(pl.origin)}, {"normal", vec(pl.normal)}, {"e1", vec(pl.e1)}, {"e2", vec(pl.e2)}}},
              {"stage", {{"u", {st.u0, st.u1}}, {"v", {st.v0, st.v1}}}},
              {"probes", probe_list(capture.manifest.probes)},
              {"heldout", heldout ? probe_list(heldout->probes) : json::array()},
              {"lights", json::array()},
              {"mesh", nullptr},
              // Occluders (issue [8], chunk OCCL): {"name", "vertices": [x,y,z,...],
              // "triangles": [i,j,k,...]} entries, the opaque cells of each layer.
              {"occluders", json::array()}};
  if (!is_pfield_path(source)) return doc;
  PfieldReader rd(source);
  PfieldMeta meta = read_pfield_meta(rd);
  const DirectLight direct = read_pfield_direct(rd, meta.probes);
  doc["lights"] = lights_json(direct, meta.units);
  if (direct.occluders() && !direct.occluders()->empty()) doc["occluders"] = occluders_json(direct);
  if (rd.has(fourcc("INDR")))
    doc["mesh"] = mesh_json(IndirectLight::deserialise(rd.chunk(fourcc("INDR")), source.string() + ": chunk INDR"));
  return doc;
}

}  // namespace pf
