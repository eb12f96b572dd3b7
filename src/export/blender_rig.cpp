#include "export/blender_rig.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include <algorithm>
#include <limits>
#include "export/emitter_fit.h"
#include "export/emitter_variation.h"
#include "export/export_assets.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "occluders/occluder_mesh.h"

namespace pf {
namespace {

nlohmann::json vec_json(const Vec3& v, double s = 1) { return {v.x * s, v.y * s, v.z * s}; }

// The emitter's variation (export/emitter_variation.h): its subdivided polygon with a radiance per
// vertex, and the direction factor D as a grey EXR beside rig.json, with the plane the script
// intersects and the map from that plane to the texture's (u, v): u = dot(s, u_axis) + u_offset for
// s in Blender units.
nlohmann::json variation_json(const std::filesystem::path& dir, const EmitterVariation& v, const CapturePlane& plane,
                              const std::string& name, double gain, const RigOptions& o) {
  nlohmann::json verts = nlohmann::json::array(), rad = nlohmann::json::array();
  for (const Vec3& p : v.vertices) verts.push_back(vec_json(p, o.scale));
  for (const Rgb& r : v.radiance) rad.push_back({r.r * gain, r.g * gain, r.b * gain});
  Image img(v.grid, v.grid);
  // Row 0 of the file is the top of the image, Blender's v = 1: cell row j goes to file row grid-1-j.
  for (int j = 0; j < v.grid; ++j)
    for (int i = 0; i < v.grid; ++i) img.at(i, v.grid - 1 - j) = Rgb(v.direction[static_cast<size_t>(j) * v.grid + i]);
  const std::string texture = name + "_direction.exr";
  write_exr(dir / texture, img);
  auto axis = [&](const Vec3& e, double lo, double hi) {
    const Vec3 a = e / (o.scale * (hi - lo));  // plane units per Blender unit, over the cells' span
    const double offset = -dot(plane.origin * o.scale, a) - lo / (hi - lo);
    return nlohmann::json{{"axis", vec_json(a)}, {"offset", offset}};
  };
  // The smoothing width of D in capture units (null: one plane over the stage).
  nlohmann::json width = std::isinf(v.width) ? nlohmann::json(nullptr) : nlohmann::json(v.width);
  return {{"vertices", verts},
          {"triangles", v.triangles},
          {"radiance", rad},
          {"direction", {{"texture", texture},
                         {"width", width},
                         {"plane_origin", vec_json(plane.origin, o.scale)},
                         {"plane_normal", vec_json(plane.normal)},
                         {"u", axis(plane.e1, v.lo.x, v.hi.x)},
                         {"v", axis(plane.e2, v.lo.y, v.hi.y)}}}};
}

nlohmann::json emitters_json(const std::filesystem::path& dir, const DirectLight& direct, const RigOptions& o) {
  const double gain = std::exp2(o.exposure_stops);
  nlohmann::json out = nlohmann::json::array();
  for (const RigEmitter& e : fit_emitters(direct)) {
    nlohmann::json poly = nlohmann::json::array();
    for (const Vec3& p : e.polygon) poly.push_back(vec_json(p, o.scale));
    nlohmann::json j = {{"name", e.name},
                        {"polygon", poly},
                        {"normal", vec_json(e.normal)},
                        {"radiance", {e.radiance.r * gain, e.radiance.g * gain, e.radiance.b * gain}},
                        {"oriented", e.oriented},
                        {"area", e.area * o.scale * o.scale}};
    if (o.variation) {
      j["variation"] = variation_json(dir, fit_variation(direct, e.cluster, e), direct.plane(), e.name, gain, o);
    }
    out.push_back(std::move(j));
  }
  return out;
}

// Floor vertices: the area-weighted inward normal of their faces within 30 degrees of `up`.
std::vector<bool> floor_vertices(const TriMesh& m, const Vec3& up) {
  std::vector<Vec3> n(m.vertices.size(), Vec3(0, 0, 0));
  for (const auto& t : m.triangles) {
    // Stored counter-clockwise seen from outside: the cross product points outward.
    Vec3 outward = cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]);
    for (int k : t) n[k] = n[k] - outward;
  }
  std::vector<bool> floor(n.size());
  for (size_t i = 0; i < n.size(); ++i) floor[i] = length(n[i]) > 0 && dot(n[i], up) > 0.866 * length(n[i]);
  return floor;
}

// The reconstructed floor: its vertices (mask) and their heights below the centre, sorted.
struct Floor {
  std::vector<bool> vertex;
  std::vector<double> heights;
};

Floor floor_of(const TriMesh& m, const Vec3& c, const Vec3& up) {
  Floor f{floor_vertices(m, up), {}};
  for (size_t i = 0; i < f.vertex.size(); ++i) {
    const double h = dot(m.vertices[i] - c, up);
    f.vertex[i] = f.vertex[i] && h < 0;
    if (f.vertex[i]) f.heights.push_back(h);
  }
  std::sort(f.heights.begin(), f.heights.end());
  return f;
}

// Every vertex pushed outward about the centre by 1 + margin; floor vertices further, radially (the
// texture, a function of the direction from the centre, is unchanged) to margin x the floor's depth
// below its 5th-percentile height: a reconstructed floor is bumpy (-89 to -105 mm on two_lights,
// whose table is at -100), and a user's ground laid at its height must lie above it, not cut through.
std::vector<Vec3> pushed_vertices(const TriMesh& m, const Floor& floor, const Vec3& c, const Vec3& up, double margin) {
  // The 5th percentile, not the minimum: one stray low vertex must not sink the whole floor.
  const double low = floor.heights.empty() ? 0 : floor.heights[floor.heights.size() / 20];
  std::vector<Vec3> out;
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    Vec3 d = m.vertices[i] - c;
    double s = 1 + margin;
    // At most twice as far: a "floor" vertex just under the capture plane (a ledge) stays near.
    if (floor.vertex[i] && low < 0) s = std::clamp(low * (1 + margin) / dot(d, up), s, 2.0);
    out.push_back(c + d * s);
  }
  return out;
}

// Triangles reversed: the bounding mesh is stored counter-clockwise seen from outside, the rig's faces
// look inward (the side that emits).
nlohmann::json room_json(const IndirectLight& room, const Vec3& up, const RigOptions& o) {
  const Vec3 c = room.centre();
  const Floor floor = floor_of(room.mesh(), c, up);
  nlohmann::json v = nlohmann::json::array(), t = nlohmann::json::array();
  for (const Vec3& p : pushed_vertices(room.mesh(), floor, c, up, o.mesh_margin)) v.push_back(vec_json(p, o.scale));
  for (const auto& tri : room.mesh().triangles) t.push_back({tri[0], tri[2], tri[1]});
  // Heights of the reconstructed floor (before the push): where a user's ground goes.
  const auto& fz = floor.heights;
  nlohmann::json fl = fz.empty() ? nlohmann::json(nullptr)
                                 : nlohmann::json{{"lowest", fz.front() * o.scale},
                                                  {"median", fz[fz.size() / 2] * o.scale},
                                                  {"highest", fz.back() * o.scale}};
  return {{"vertices", v},
          {"triangles", t},
          {"floor_below_centre", fl},
          {"centre", vec_json(c, o.scale)},
          {"texture", "room.exr"},
          {"strength", std::exp2(o.exposure_stops)},
          {"margin", o.mesh_margin}};
}

}  // namespace

RigSummary write_blender_rig(const std::filesystem::path& dir, const DirectLight& direct, const IndirectLight* indirect,
                             const RigOptions& o) {
  if (!(o.scale > 0) || !std::isfinite(o.scale)) throw Error("export: --scale must be a positive number");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create the rig folder (" + ec.message() + ")");
  nlohmann::json rig = {{"format", "probefield-blender-rig"}, {"version", 2}, {"source", o.source},
                        {"scale", o.scale}, {"exposure_stops", o.exposure_stops}};
  rig["emitters"] = emitters_json(dir, direct, o);
  RigSummary sum;
  sum.emitters = static_cast<int>(rig["emitters"].size());
  if (indirect && o.indirect) {
    write_exr(dir / "room.exr", indirect->texture());
    rig["room"] = room_json(*indirect, direct.plane().normal, o);
    sum.room_triangles = indirect->mesh().triangles.size();
  } else {
    rig["room"] = nullptr;
  }
  rig["occluders"] = nullptr;
  if (direct.occluders() && !direct.occluders()->empty()) {
    OccluderTriangles occ = occluder_triangles(*direct.occluders(), direct.plane());
    nlohmann::json v = nlohmann::json::array();
    for (const Vec3& p : occ.vertices) v.push_back(vec_json(p, o.scale));
    rig["occluders"] = {{"vertices", v}, {"triangles", occ.triangles}};
    sum.occluder_triangles = occ.triangles.size();
  }
  write_text_atomically(dir / "rig.json", rig.dump(1) + "\n");
  // The script finds rig.json beside itself; the folder it was written to is its fallback (Blender's
  // text editor runs a script without a usable __file__).
  std::string script = "RIG_DIR_AT_EXPORT = " + nlohmann::json(std::filesystem::absolute(dir).string()).dump() + "\n";
  script += std::string(export_asset("probefield_rig.py"));
  write_text_atomically(dir / "probefield_rig.py", script);
  return sum;
}

}  // namespace pf
