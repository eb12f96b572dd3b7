#include "eval/report_occluders.h"

#include <algorithm>

namespace pf::report {

namespace {
// The sweep stored in META's report: agreement against candidate height, the chosen one marked.
void sweep_plot(Page& page, const PfieldMeta& meta, const std::string& u) {
  json rows = json::array();
  const json layers = meta.report.contains("occluders") ? meta.report["occluders"].value("layers", json::array())
                                                         : json::array();
  for (const auto& l : layers) {
    if (!l.contains("sweep")) continue;
    const std::string name = "cluster " + std::to_string(l.value("cluster", -1));
    for (const auto& s : l["sweep"]) rows.push_back({{"cluster", name}, {"height", s[0]}, {"agreement", s[1]}});
  }
  if (rows.empty()) return;
  page.plot({{"title", "agreement of the probes' views against the candidate layer height"},
             {"data", {{"values", rows}}},
             {"width", 420},
             {"height", 180},
             {"mark", {{"type", "line"}, {"point", {{"size", 12}}}}},
             {"encoding",
              {{"x", {{"field", "height"}, {"type", "quantitative"}, {"title", "height (" + u + ")"}}},
               {"y", {{"field", "agreement"}, {"type", "quantitative"}}},
               {"color", {{"field", "cluster"}, {"type", "nominal"}}}}}});
}

// The layer's opacity from above (cells block-averaged to at most 72 a side) and the probes.
void layer_plot(Page& page, const Capture& cap, const OccluderLayer& l, const std::string& u) {
  const int f = std::max(1, (std::max(l.nx, l.ny) + 71) / 72);
  json rows = json::array();
  for (int j = 0; j < l.ny; j += f)
    for (int i = 0; i < l.nx; i += f) {
      double s = 0;
      int n = 0;
      for (int b = j; b < std::min(l.ny, j + f); ++b)
        for (int a = i; a < std::min(l.nx, i + f); ++a) s += l.transmittance[static_cast<size_t>(b) * l.nx + a], ++n;
      const double op = 1 - s / (255.0 * n);
      if (op < 0.05) continue;
      const Vec3 c = l.corner(cap.plane, i + 0.5 * f, j + 0.5 * f);
      rows.push_back({{"kind", "cell"}, {"x", c.x}, {"y", c.y}, {"opacity", op}});
    }
  for (const auto& p : cap.probes) rows.push_back({{"kind", "probe"}, {"x", p.position.x}, {"y", p.position.y}});
  auto only = [](const char* k) { return json::array({{{"filter", fmt::format("datum.kind == '{}'", k)}}}); };
  json x = {{"field", "x"}, {"type", "quantitative"}, {"title", "x (" + u + ")"}, {"scale", {{"zero", false}}}};
  json y = {{"field", "y"}, {"type", "quantitative"}, {"title", "y (" + u + ")"}, {"scale", {{"zero", false}}}};
  page.plot({{"title", fmt::format("occluder layer of cluster {} at height {:.1f} {} (opacity; dots: probes)", l.cluster,
                                   l.height, u)},
             {"data", {{"values", rows}}},
             {"width", 380},
             {"height", 380},
             {"layer", json::array({{{"transform", only("cell")},
                                     {"mark", {{"type", "square"}, {"size", 30}}},
                                     {"encoding",
                                      {{"x", x},
                                       {"y", y},
                                       {"color", {{"field", "opacity"}, {"type", "quantitative"},
                                                  {"scale", {{"scheme", "greys"}, {"domain", {0, 1}}}}}}}}},
                                    {{"transform", only("probe")},
                                     {"mark", {{"type", "point"}, {"color", "#d62728"}, {"size", 8}, {"filled", true}}},
                                     {"encoding", {{"x", x}, {"y", y}}}}})}});
}
}  // namespace

void occluder_section(Page& page, const Capture& cap, const PfieldMeta& meta, const DirectLight& direct) {
  if (!direct.occluders() || direct.occluders()->empty()) return;
  page.section("Occluders",
               "Per light, the opacity layer of what blocks it between the capture plane and the light, found where "
               "the probes' views agree (docs/occluders.md). The direct part's shadows are cast by these layers.");
  sweep_plot(page, meta, meta.units);
  for (const auto& l : direct.occluders()->layers) layer_plot(page, cap, l, meta.units);
  page.end_section();
}

}  // namespace pf::report
