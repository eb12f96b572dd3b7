#include "eval/report_indirect.h"

#include <algorithm>
#include <cmath>

#include "core/sphere_map.h"
#include "eval/report.h"

// The indirect part (issue [4]) lives in its own branch until it lands; the report shows it as soon
// as the library holds it. CMake defines PF_REPORT_HAS_INDIRECT when src/indirect/indirect_light.h
// exists (cmake/report_assets.cmake): a compile definition, unlike __has_include, changes ccache's
// hash, so a cached object built without the header is never reused with it.
#if PF_REPORT_HAS_INDIRECT
#include "indirect/indirect_light.h"
#endif

namespace pf::report {

void indirect_section(Page& page, const PfieldReader& rd, const std::string& units) {
#if PF_REPORT_HAS_INDIRECT
  if (!rd.has(fourcc("INDR"))) return;  // built with --no-indirect, or before the indirect part existed
  IndirectLight il = IndirectLight::deserialise(rd.chunk(fourcc("INDR")), rd.path().string() + ": chunk INDR");
  const Image& tex = il.texture();
  page.section("Indirect light: the bounding mesh",
               fmt::format("The room as a luminous mesh ({}, {} vertices, {} triangles) around ({:.1f}, {:.1f}, "
                           "{:.1f}) {}; its HDR texture and its distance from that centre, both as equirect images "
                           "(centre column +X, top +Z).",
                           html_escape(mesh_kind_name(il.kind())), il.mesh().vertices.size(),
                           il.mesh().triangles.size(), il.centre().x, il.centre().y, il.centre().z,
                           html_escape(units)));
  if (!il.mesh_report().empty()) page.html("<p class=\"intro\">" + html_escape(il.mesh_report()) + "</p>\n");
  // Depth from the centre per texel direction, shown as grey: near = light, far = dark.
  SphereMap map(Projection::Equirect, tex.width, tex.height);
  Image depth(tex.width, tex.height);
  double dmax = 0;
  std::vector<double> d(tex.size());
  for (int r = 0; r < tex.height; ++r)
    for (int c = 0; c < tex.width; ++c) {
      d[size_t(r) * tex.width + c] = il.depth(map.pixel_direction(c, r));
      dmax = std::max(dmax, d[size_t(r) * tex.width + c]);
    }
  for (size_t i = 0; i < d.size(); ++i) depth.pixels[i] = Rgb(dmax > 0 ? float(1.0 - 0.85 * d[i] / dmax) : 0.0f);
  page.html("<div class=\"strip\"><figure><img class=\"wide\" alt=\"bounding mesh texture\" src=\"" +
            png_data_uri(tex, auto_exposure(tex)) + "\"><figcaption>texture (median luminance at 0.25, sRGB)" +
            "</figcaption></figure><figure><img class=\"wide\" alt=\"bounding mesh depth\" src=\"" +
            png_data_uri(depth, 1.0f) +
            fmt::format("\"><figcaption>distance from the centre (white near, dark up to {:.0f} {})</figcaption>"
                        "</figure></div>\n",
                        dmax, html_escape(units)));
  page.end_section();
#else
  (void)page, (void)rd, (void)units;
#endif
}

}  // namespace pf::report
