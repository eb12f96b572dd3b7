#include "eval/report_direct.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "core/delaunay.h"
#include "core/progress.h"
#include "direct/clustering.h"
#include "direct/direct_rays.h"
#include "direct/ray_structure.h"
#include "segment/split.h"

namespace pf::report {

namespace {

constexpr const char* kPointColour = "#1f5fbf";

// The way an oriented cluster's emitter faces (its plane normal reversed); parallel planes have none.
std::string normal_text(const DirectCluster& c) {
  if (!c.oriented) return "-";
  return fmt::format("({:.3f}, {:.3f}, {:.3f})", -c.frame.normal.x, -c.frame.normal.y, -c.frame.normal.z);
}

// Top (x, y) and side (x, z) views of every cluster's extent polygon with the probes, the stage
// (the probes' bounding box) and the capture plane: where the lights are, at a glance.
void overview_plots(Page& page, const Capture& cap, const DirectLight& d, const std::string& u) {
  json rows = json::array();
  for (size_t i = 0; i < d.clusters().size(); ++i) {
    const auto& ext = d.clusters()[i].extent;
    for (size_t k = 0; k <= ext.size() && !ext.empty(); ++k) {
      const Vec3& p = ext[k % ext.size()];
      rows.push_back({{"kind", "extent"}, {"cluster", fmt::format("cluster {}", i)}, {"order", k}, {"x", p.x},
                      {"y", p.y}, {"z", p.z}});
    }
  }
  Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
  for (const auto& pr : cap.probes) {
    lo = min(lo, pr.position), hi = max(hi, pr.position);
    rows.push_back({{"kind", "probe"}, {"x", pr.position.x}, {"y", pr.position.y}, {"z", pr.position.z}});
  }
  const double zc = cap.plane.origin.z;
  int k = 0;
  for (Vec2 c : {Vec2(lo.x, lo.y), Vec2(hi.x, lo.y), Vec2(hi.x, hi.y), Vec2(lo.x, hi.y), Vec2(lo.x, lo.y)})
    rows.push_back({{"kind", "stage"}, {"cluster", "stage"}, {"order", k++}, {"x", c.x}, {"y", c.y}, {"z", zc}});
  auto filter = [](const char* kind) { return json::array({{{"filter", fmt::format("datum.kind == '{}'", kind)}}}); };
  auto view = [&](const char* vaxis, const std::string& title) {
    json x = {{"field", "x"}, {"type", "quantitative"}, {"title", "x (" + u + ")"}, {"scale", {{"zero", false}}}};
    json y = {{"field", vaxis}, {"type", "quantitative"}, {"title", std::string(vaxis) + " (" + u + ")"},
              {"scale", {{"zero", false}}}};
    json layers = json::array(
        {{{"transform", filter("extent")},
          {"mark", {{"type", "line"}, {"strokeWidth", 2}}},
          {"encoding", {{"x", x}, {"y", y}, {"order", {{"field", "order"}}}, {"color", {{"field", "cluster"}, {"type", "nominal"}}}}}},
         {{"transform", filter("stage")},
          {"mark", {{"type", "line"}, {"color", "#000"}, {"strokeDash", {4, 3}}}},
          {"encoding", {{"x", x}, {"y", y}, {"order", {{"field", "order"}}}}}},
         {{"transform", filter("probe")},
          {"mark", {{"type", "point"}, {"size", 10}, {"color", "#777"}}},
          {"encoding", {{"x", x}, {"y", y}}}}});
    page.plot({{"title", title}, {"width", 360}, {"height", 300}, {"data", {{"values", rows}}}, {"layer", layers}});
  };
  view("y", "top view: cluster extents, probes (grey) and the stage (dashed)");
  view("z", "side view (x, z): cluster extents, probes on the capture plane, the stage (dashed)");
}

void lights_table(Page& page, const PfieldMeta& meta, const DirectLight& d,
                  const std::vector<size_t>* before_points) {
  std::string t =
      "<table id=\"lights-table\"><tr><th>cluster</th><th>position</th><th>plane</th><th>normal</th><th>height</th><th>hull area</th>"
      "<th>power (r, g, b)</th><th>rays</th><th>probes</th><th>points</th>";
  if (before_points) t += "<th>points before decimation</th>";
  t += "</tr>\n";
  for (size_t i = 0; i < d.clusters().size(); ++i) {
    const auto& c = d.clusters()[i];
    t += fmt::format(
        "<tr><td>{}</td><td>({:.1f}, {:.1f}, {:.1f})</td><td>{}</td><td>{}</td><td>{:.1f}</td><td>{:.4g}</td><td>({:.4g}, {:.4g}, "
        "{:.4g})</td><td>{}</td><td>{}</td><td>{}</td>",
        i, c.position.x, c.position.y, c.position.z, c.oriented ? "oriented" : "parallel", normal_text(c), c.height,
        c.hull_area, c.power.r, c.power.g, c.power.b, c.rays,
        c.probes_seeing, c.points.size());
    if (before_points) t += fmt::format("<td>{}</td>", (*before_points)[i]);
    t += "</tr>\n";
  }
  t += "</table>\n";
  page.html(fmt::format("<p>{} clusters; units {}; threshold luminance {:.4g}.</p>\n", d.clusters().size(),
                        html_escape(meta.units), meta.threshold));
  page.html(t);
}

void histogram_plot(Page& page, const PfieldMeta& meta) {
  const json& h = meta.report.contains("histogram") ? meta.report["histogram"] : json();
  if (!h.is_object() || !h.contains("counts") || h["counts"].empty()) {
    page.html("<p>This .pfield records no energy histogram (threshold given with --direct-threshold).</p>\n");
    return;
  }
  const double lo = h.value("log10_min", 0.0), hi = h.value("log10_max", 0.0);
  const auto counts = h["counts"].get<std::vector<double>>();
  const double bw = (hi - lo) / counts.size();
  json bins = json::array();
  for (size_t i = 0; i < counts.size(); ++i)
    if (counts[i] > 0)
      bins.push_back({{"lo", lo + i * bw}, {"hi", lo + (i + 1) * bw}, {"count", counts[i]}});
  json marks = json::array();
  auto mark = [&](const char* key, const char* label) {
    int b = h.value(key, -1);
    if (b >= 0) marks.push_back({{"x", lo + (b + 0.5) * bw}, {"label", label}});
  };
  mark("crest", "first crest");
  mark("trough", "trough");
  mark("second_crest", "direct crest");
  json layers = json::array();
  layers.push_back({{"data", {{"values", bins}}},
                    {"mark", {{"type", "rect"}, {"color", "#5b7fb5"}}},
                    {"encoding",
                     {{"x", {{"field", "lo"}, {"type", "quantitative"}, {"title", "log10 luminance"}}},
                      {"x2", {{"field", "hi"}}},
                      {"y", {{"field", "count"}, {"type", "quantitative"}, {"scale", {{"type", "log"}}},
                             {"title", "pixels (all probes)"}}},
                      {"y2", {{"datum", 0.8}}},
                      {"tooltip", json::array({{{"field", "lo"}, {"format", ".2f"}}, {{"field", "count"}}})}}}});
  if (!marks.empty())
    layers.push_back({{"data", {{"values", marks}}},
                      {"mark", {{"type", "rule"}, {"strokeDash", {4, 3}}, {"color", "#777"}}},
                      {"encoding", {{"x", {{"field", "x"}, {"type", "quantitative"}}},
                                    {"tooltip", json::array({{{"field", "label"}}, {{"field", "x"}, {"format", ".2f"}}})}}}});
  if (std::isfinite(meta.threshold))
    layers.push_back({{"data", {{"values", json::array({{{"x", std::log10(meta.threshold)},
                                                          {"label", fmt::format("threshold {:.4g}", meta.threshold)}}})}}},
                      {"layer", json::array({
                                    {{"mark", {{"type", "rule"}, {"color", "#d62728"}, {"strokeWidth", 2}}},
                                     {"encoding", {{"x", {{"field", "x"}, {"type", "quantitative"}}}}}},
                                    {{"mark", {{"type", "text"}, {"align", "left"}, {"dx", 4}, {"dy", -6},
                                               {"color", "#d62728"}}},
                                     {"encoding", {{"x", {{"field", "x"}, {"type", "quantitative"}}},
                                                   {"y", {{"value", 8}}},
                                                   {"text", {{"field", "label"}}}}}},
                                })}});
  page.plot({{"width", 640}, {"height", 240}, {"title", "energy histogram (log luminance) and the direct threshold"},
             {"layer", layers}});
}

struct Recomputed {
  DirectRays rays;
  ClusteringResult clusters;
  std::vector<DirectCluster> before;  // structures without decimation
  bool matches = false;
};

Recomputed recompute(const Capture& cap, const PfieldMeta& meta, const DirectLight& after, bool progress) {
  Recomputed r;
  SplitOptions so;
  so.threshold = meta.threshold;
  SplitResult split = split_direct_indirect(cap, so);
  if (!split.has_direct) return r;
  r.rays = extract_direct_rays(cap, split);
  r.clusters = cluster_direct_rays(cap, r.rays, ClusterOptions{});
  const auto& a = after.clusters();
  if (r.clusters.clusters.size() != a.size()) return r;
  for (size_t i = 0; i < a.size(); ++i) {
    const auto& c = r.clusters.clusters[i];
    if (c.rays != a[i].rays || std::abs(c.height - a[i].height) > 1e-6 * std::max(1.0, std::abs(a[i].height)))
      return r;
  }
  PixelLabels labels = label_pixels(cap, r.rays, r.clusters.clusters);
  StructureOptions keep_all;
  keep_all.decimation_tolerance = 0;  // the points before decimation
  if (meta.report.contains("options") && meta.report["options"].contains("point_radius"))
    keep_all.radius_pixels = meta.report["options"]["point_radius"].get<double>();
  r.before.resize(a.size());
  Progress bar("report: clusters before decimation", static_cast<int64_t>(a.size()), progress);
  tbb::parallel_for(size_t(0), a.size(), [&](size_t i) {
    StructureStats st;
    r.before[i] = build_cluster_structure(cap, r.rays, r.clusters.clusters[i], static_cast<int>(i), labels,
                                          keep_all, &st);
    bar.advance();
  });
  bar.done();
  r.matches = true;
  return r;
}

void hull_plot(Page& page, const Capture& cap, const Recomputed& r, const DirectLight& after, const std::string& u) {
  const auto& a = after.clusters();
  json rows = json::array();
  std::vector<std::vector<std::pair<double, double>>> curves(a.size());
  ClusterOptions co;
  tbb::parallel_for(size_t(0), a.size(), [&](size_t i) {
    const double h0 = a[i].height;
    if (!(h0 > 0)) return;
    // The clustering's own search range (x/8 .. x8 around its heights), sampled geometrically.
    const int n = 64;
    for (int k = 0; k <= n; ++k) {
      double h = h0 / 8 * std::pow(64.0, double(k) / n);
      curves[i].push_back({h, cluster_hull_area(cap, r.rays, r.clusters.clusters[i], h, co.hull_max_rays)});
    }
  });
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string name = "cluster " + std::to_string(i);
    for (auto [h, area] : curves[i])
      if (area > 0) rows.push_back({{"kind", "curve"}, {"cluster", name}, {"height", h}, {"area", area}});
    rows.push_back({{"kind", "chosen"}, {"cluster", name}, {"height", a[i].height}, {"area", a[i].hull_area}});
  }
  auto only = [](const char* kind) { return json::array({{{"filter", fmt::format("datum.kind == '{}'", kind)}}}); };
  json hx = {{"field", "height"}, {"type", "quantitative"}, {"scale", {{"type", "log"}}},
             {"axis", {{"tickCount", 4}, {"format", "~s"}}},
             {"title", "height above the capture plane (" + u + ")"}};
  json ay = {{"field", "area"}, {"type", "quantitative"}, {"scale", {{"type", "log"}}},
             {"axis", {{"tickCount", 5}, {"format", "~s"}}},
             {"title", "hull area (" + u + "²)"}};
  json tip = json::array({{{"field", "height"}, {"format", ".1f"}}, {{"field", "area"}, {"format", ".4g"}}});
  page.plot({{"title", "convex-hull area of each cluster's ray intersections against plane height (red: chosen)"},
             {"data", {{"values", rows}}},
             {"facet", {{"field", "cluster"}, {"type", "nominal"}, {"title", nullptr}}},
             {"columns", 3},
             {"resolve", {{"scale", {{"x", "independent"}, {"y", "independent"}}}}},
             {"spec",
              {{"width", 230},
               {"height", 170},
               {"layer", json::array({{{"transform", only("curve")},
                                       {"mark", {{"type", "line"}, {"point", {{"size", 10}}}}},
                                       {"encoding", {{"x", hx}, {"y", ay}, {"tooltip", tip}}}},
                                      {{"transform", only("chosen")},
                                       {"mark", {{"type", "rule"}, {"color", "#d62728"}, {"strokeWidth", 1.5}}},
                                       {"encoding", {{"x", hx}}}},
                                      {{"transform", only("chosen")},
                                       {"mark", {{"type", "point"}, {"color", "#d62728"}, {"filled", true}, {"size", 50}}},
                                       {"encoding", {{"x", hx}, {"y", ay}, {"tooltip", tip}}}}})}}}});
}

// One cluster on its plane: ray intersections (subsampled), representative points and triangle
// edges, before and after decimation side by side on shared axes.
void cluster_plot(Page& page, const Capture& cap, const Recomputed* r, const DirectLight& after, size_t i,
                  const std::string& u) {
  const DirectCluster& c = after.clusters()[i];
  json rows = json::array();
  auto add_stage = [&](const std::vector<Vec2>& pts, const char* stage) {
    std::set<std::pair<int, int>> edges;  // each edge once, whichever triangles share it
    for (const auto& t : delaunay_triangulate(pts))
      for (int e = 0; e < 3; ++e) edges.insert(std::minmax(t[e], t[(e + 1) % 3]));
    for (const auto& p : pts) rows.push_back({{"kind", "point"}, {"stage", stage}, {"u", p.x}, {"v", p.y}});
    for (auto [a, b] : edges)
      rows.push_back({{"kind", "edge"}, {"stage", stage}, {"u", pts[a].x}, {"v", pts[a].y}, {"u2", pts[b].x},
                      {"v2", pts[b].y}});
  };
  std::vector<std::string> stages;
  if (r) {
    // Ray intersections on the chosen plane, deterministically subsampled to about 1500 per stage.
    const RayCluster& rc = r->clusters.clusters[i];
    std::vector<Vec2> q;
    for (int b : rc.blobs) {
      const auto& blob = r->rays.blobs[b];
      const Vec3& o = cap.probes[blob.probe].position;
      for (size_t k = blob.first; k < blob.first + blob.count; ++k) {
        const Vec3& d = r->rays.rays[k].dir;
        double t = c.frame.hit(o, d);
        if (t > 0) q.push_back(c.frame.to_plane(o + d * t));
      }
    }
    const size_t stride = std::max<size_t>(1, q.size() / 1500);
    for (const char* stage : {"before decimation", "after decimation"})
      for (size_t k = 0; k < q.size(); k += stride)
        rows.push_back({{"kind", "ray"}, {"stage", stage}, {"u", q[k].x}, {"v", q[k].y}});
    add_stage(r->before[i].points, "before decimation");
    stages.push_back("before decimation");
  }
  add_stage(c.points, "after decimation");
  stages.push_back("after decimation");
  // Square axes with one scale for u and v, so the cluster's shape is not distorted.
  double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
  for (const auto& row : rows) {
    u0 = std::min(u0, row["u"].get<double>()), u1 = std::max(u1, row["u"].get<double>());
    v0 = std::min(v0, row["v"].get<double>()), v1 = std::max(v1, row["v"].get<double>());
  }
  double half = 0.55 * std::max({u1 - u0, v1 - v0, 1e-6}), cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
  json xs = {{"domain", {cu - half, cu + half}}, {"nice", false}, {"zero", false}};
  json ys = {{"domain", {cv - half, cv + half}}, {"nice", false}, {"zero", false}};
  auto filter = [](const char* kind) { return json::array({{{"filter", fmt::format("datum.kind == '{}'", kind)}}}); };
  json ux = {{"field", "u"}, {"type", "quantitative"}, {"scale", xs}, {"title", "plane u (" + u + ")"}};
  json vy = {{"field", "v"}, {"type", "quantitative"}, {"scale", ys}, {"title", "plane v (" + u + ")"}};
  json layers = json::array(
      {{{"transform", filter("ray")},
        {"mark", {{"type", "circle"}, {"size", 6}, {"color", "#f2b134"}, {"opacity", 0.5}}},
        {"encoding", {{"x", ux}, {"y", vy}}}},
       {{"transform", filter("edge")},
        {"mark", {{"type", "rule"}, {"color", "#555"}, {"strokeWidth", 0.6}}},
        {"encoding", {{"x", ux}, {"y", vy}, {"x2", {{"field", "u2"}}}, {"y2", {{"field", "v2"}}}}}},
       {{"transform", filter("point")},
        {"mark", {{"type", "circle"}, {"size", 22}, {"color", kPointColour}}},
        {"encoding", {{"x", ux}, {"y", vy},
                      {"tooltip", json::array({{{"field", "u"}, {"format", ".2f"}}, {{"field", "v"}, {"format", ".2f"}}})}}}}});
  const std::string plane_text =
      c.oriented ? fmt::format("on its own oriented plane, facing {} (frame origin height {:.1f} {})", normal_text(c), c.height, u)
                 : fmt::format("on its plane parallel to the capture plane at height {:.1f} {}", c.height, u);
  page.plot({{"title", fmt::format("cluster {} {} ({} -> {} points)", i, plane_text,
                                   r ? r->before[i].points.size() : c.points.size(), c.points.size())},
             {"data", {{"values", rows}}},
             {"facet", {{"column", {{"field", "stage"}, {"type", "nominal"}, {"sort", stages}, {"title", nullptr}}}}},
             {"spec", {{"width", 300}, {"height", 300}, {"layer", layers}}}});
}

}  // namespace

void direct_sections(Page& page, const Capture& cap, const PfieldMeta& meta, const DirectLight& after,
                     bool progress) {
  const std::string& u = meta.units;
  page.section("Direct light", "The clusters of direct rays the field holds (as <code>probefield lights</code> "
                               "reports them), each on its own virtual plane: parallel to the capture plane for "
                               "compact lights, with a fitted pose for extended emitters.");
  if (!meta.has_direct || after.empty()) {
    page.html("<p>No direct light: this field holds the indirect part only.</p>\n");
    histogram_plot(page, meta);
    page.end_section();
    return;
  }
  Recomputed r = recompute(cap, meta, after, progress);
  std::vector<size_t> before_points;
  for (const auto& c : r.before) before_points.push_back(c.points.size());
  lights_table(page, meta, after, r.matches ? &before_points : nullptr);
  page.end_section();

  page.section("Where the lights are", "Every cluster's extent (the hull polygon of its rays on its plane) from "
                                       "above and from the side, with the probes and the stage.");
  overview_plots(page, cap, after, u);
  page.end_section();

  page.section("Energy histogram", "Luminance of every pixel of every probe, log scale; the direct threshold is "
                                   "the log-midpoint of the valley around the deepest trough between the indirect "
                                   "crest and the direct one (docs/direct.md explains why not the paper's "
                                   "crest-trough midpoint), or the --direct-threshold given to build.");
  histogram_plot(page, meta);
  page.end_section();

  page.section("Virtual plane heights",
               "Per cluster, the convex-hull area of its rays' intersections with planes at each height; the "
               "build keeps the height of the smallest hull (the light's depth).");
  if (r.matches) hull_plot(page, cap, r, after, u);
  else page.html("<p>Not shown: recomputing the clusters from the capture did not reproduce the stored ones "
                 "(the field was built with other options).</p>\n");
  page.end_section();

  page.section("Clusters on their planes",
               "Ray intersections (yellow), representative points (blue) and their Delaunay triangulation, before "
               "and after decimation, in each plane's own 2-D frame (u, v along its axes e1, e2).");
  for (size_t i = 0; i < after.clusters().size(); ++i) cluster_plot(page, cap, r.matches ? &r : nullptr, after, i, u);
  page.end_section();
}

}  // namespace pf::report
