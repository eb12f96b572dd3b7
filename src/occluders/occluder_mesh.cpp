#include "occluders/occluder_mesh.h"

#include <fmt/format.h>

#include "core/error.h"
#include "core/image.h"
#include "io/atomic_file.h"
#include "io/image_io.h"

namespace pf {

OccluderTriangles occluder_triangles(const OccluderSet& occ, const CapturePlane& plane) {
  OccluderTriangles m;
  for (const auto& l : occ.layers)
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx;) {
        if (l.transmittance[static_cast<size_t>(j) * l.nx + i] >= 128) {
          ++i;
          continue;
        }
        int e = i;
        while (e < l.nx && l.transmittance[static_cast<size_t>(j) * l.nx + e] < 128) ++e;
        const int v = static_cast<int>(m.vertices.size());
        m.vertices.push_back(l.corner(plane, i, j)), m.vertices.push_back(l.corner(plane, e, j));
        m.vertices.push_back(l.corner(plane, e, j + 1)), m.vertices.push_back(l.corner(plane, i, j + 1));
        m.triangles.push_back({v, v + 1, v + 2}), m.triangles.push_back({v, v + 2, v + 3});
        i = e;
      }
  return m;
}

namespace {
void write_ply(const OccluderTriangles& m, const std::filesystem::path& out) {
  std::string s = fmt::format(
      "ply\nformat ascii 1.0\ncomment probefield occluders: opaque cells of the opacity layers\n"
      "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n"
      "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
      m.vertices.size(), m.triangles.size());
  for (const auto& v : m.vertices) s += fmt::format("{:.6g} {:.6g} {:.6g}\n", v.x, v.y, v.z);
  for (const auto& t : m.triangles) s += fmt::format("3 {} {} {}\n", t[0], t[1], t[2]);
  write_text_atomically(out, s);
}

// One quad per layer, textured with its opacity (1 - transmittance) as linear EXR: `map_d`.
void write_obj(const OccluderSet& occ, const CapturePlane& plane, const std::filesystem::path& out) {
  const std::string stem = out.stem().string();
  std::string obj = fmt::format("# probefield occluder layers\nmtllib {}.mtl\n", stem), mtl;
  int k = 0;
  for (const auto& l : occ.layers) {
    const std::string tex = fmt::format("{}_layer{}.exr", stem, k);
    Image a(l.nx, l.ny);
    // Image row 0 is the top: the layer's last row of cells.
    for (int j = 0; j < l.ny; ++j)
      for (int i = 0; i < l.nx; ++i)
        a.at(i, l.ny - 1 - j) = Rgb(1.0f - l.transmittance[static_cast<size_t>(j) * l.nx + i] / 255.0f);
    write_exr(out.parent_path() / tex, a);
    for (auto c : {l.corner(plane, 0, 0), l.corner(plane, l.nx, 0), l.corner(plane, l.nx, l.ny), l.corner(plane, 0, l.ny)})
      obj += fmt::format("v {:.6g} {:.6g} {:.6g}\n", c.x, c.y, c.z);
    obj += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
    obj += fmt::format("usemtl layer{}\n", k);
    obj += fmt::format("f {0}/{0} {1}/{1} {2}/{2} {3}/{3}\n", 4 * k + 1, 4 * k + 2, 4 * k + 3, 4 * k + 4);
    mtl += fmt::format("newmtl layer{}\nKd 0.05 0.05 0.05\nmap_d {}\n", k, tex);
    ++k;
  }
  write_text_atomically(out.parent_path() / (stem + ".mtl"), mtl);
  write_text_atomically(out, obj);
}
}  // namespace

void write_occluders(const OccluderSet& occ, const CapturePlane& plane, const std::filesystem::path& out) {
  const auto ext = out.extension();
  if (ext == ".ply") write_ply(occluder_triangles(occ, plane), out);
  else if (ext == ".obj") write_obj(occ, plane, out);
  else throw Error("mesh: the occluders' output must end in .ply or .obj: " + out.string());
}

}  // namespace pf
