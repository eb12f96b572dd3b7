#include "eval/report.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "capture/capture.h"
#include "core/error.h"
#include "core/progress.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "eval/report_assets.h"
#include "eval/report_direct.h"
#include "eval/report_occluders.h"
#include "eval/report_indirect.h"
#include "eval/report_response.h"
#include "eval/report_page.h"
#include "eval/report_stage.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "io/pfield.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace pf {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::string base64_encode(const unsigned char* data, size_t n) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  for (size_t i = 0; i < n; i += 3) {
    uint32_t v = uint32_t(data[i]) << 16;
    if (i + 1 < n) v |= uint32_t(data[i + 1]) << 8;
    if (i + 2 < n) v |= uint32_t(data[i + 2]);
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < n ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < n ? kAlphabet[v & 63] : '=');
  }
  return out;
}

std::vector<unsigned char> encode_png(const Image& img, float scale) {
  std::vector<uint8_t> px(img.size() * 3);
  for (size_t i = 0; i < img.size(); ++i)
    for (int k = 0; k < 3; ++k) px[i * 3 + k] = srgb_encode_8bit(img.pixels[i][k] * scale);
  // OpenImageIO writes into memory through an IOProxy, so no temporary file is needed.
  OIIO::Filesystem::IOVecOutput mem;
  auto out = OIIO::ImageOutput::create("report.png", &mem);
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  if (!out || !out->open("report.png", spec) || !out->write_image(OIIO::TypeDesc::UINT8, px.data()) ||
      !out->close())
    throw Error("report: cannot encode a PNG image: " + (out ? out->geterror() : OIIO::geterror()));
  return mem.buffer();
}

std::string png_data_uri(const Image& img, float scale) {
  auto png = encode_png(img, scale);
  return "data:image/png;base64," + base64_encode(png.data(), png.size());
}

float auto_exposure(const Image& img, float key) {
  if (img.empty()) return 1.0f;
  std::vector<float> y(img.size());
  for (size_t i = 0; i < img.size(); ++i) y[i] = luminance(img.pixels[i]);
  auto mid = y.begin() + y.size() / 2;
  std::nth_element(y.begin(), mid, y.end());
  return *mid > 0 ? key / *mid : 1.0f;
}

namespace {
using namespace report;

struct Bounds2 {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  void add(double x, double y) { x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y); }
};

Bounds2 probe_bounds(const Capture& cap) {
  Bounds2 b;
  for (const auto& p : cap.probes) b.add(p.position.x, p.position.y);
  return b;
}

// The board's (x0, y0, x1, y1) on the stage: as given, else the probes' bounding rectangle.
std::array<double, 4> board_extent(const ReportOptions& opts, const Capture& cap) {
  const Bounds2 b = probe_bounds(cap);
  return opts.whiteboard_extent.value_or(std::array<double, 4>{b.x0, b.y0, b.x1, b.y1});
}

void capture_section(Page& page, const Capture& cap, const Manifest* heldout, const DirectLight* lights,
                     const ReportOptions& opts) {
  const std::string& u = cap.manifest.units;
  const Bounds2 b = probe_bounds(cap);
  page.section("Capture", fmt::format("{} probes, {} {}x{}, units {}; positions seen from above (+Z), x to the "
                                      "right and y up.",
                                      cap.probes.size(), projection_name(cap.map.projection()), cap.width(),
                                      cap.height(), html_escape(u)));
  json pts = json::array();
  for (const auto& p : cap.probes)
    pts.push_back({{"x", p.position.x}, {"y", p.position.y}, {"z", p.position.z}, {"id", p.id}, {"set", "capture"}});
  if (heldout)
    for (const auto& p : heldout->probes)
      pts.push_back({{"x", p.position.x}, {"y", p.position.y}, {"z", p.position.z}, {"id", p.id}, {"set", "held out"}});
  if (lights)
    for (size_t i = 0; i < lights->clusters().size(); ++i) {
      const auto& c = lights->clusters()[i];
      pts.push_back({{"x", c.position.x}, {"y", c.position.y}, {"z", c.position.z}, {"id", "cluster " + std::to_string(i)},
                     {"set", "light"}});
    }
  json layers = json::array();
  Bounds2 view = b;
  if (opts.whiteboard) {
    Image board = read_image(*opts.whiteboard);
    const std::array<double, 4> e = board_extent(opts, cap);
    if (!(e[2] > e[0] && e[3] > e[1]))
      throw Error(opts.whiteboard->string() + ": the white board's extent is empty (give --whiteboard-extent)");
    view.add(e[0], e[1]), view.add(e[2], e[3]);
    // The board is shown at the exposure that puts its median at mid grey, so shadows and bright
    // patches under the lights are both visible.
    layers.push_back({{"data", {{"values", json::array({{{"x0", e[0]}, {"y0", e[1]}, {"x1", e[2]}, {"y1", e[3]},
                                                         {"url", png_data_uri(board, auto_exposure(board, 0.35f))}}})}}},
                      {"mark", {{"type", "image"}, {"aspect", false}}},
                      {"encoding", {{"x", {{"field", "x0"}, {"type", "quantitative"}}},
                                    {"x2", {{"field", "x1"}}},
                                    {"y", {{"field", "y1"}, {"type", "quantitative"}}},
                                    {"y2", {{"field", "y0"}}},
                                    {"url", {{"field", "url"}, {"type", "nominal"}}}}}});
  }
  const double pad = 0.05 * std::max(view.x1 - view.x0, view.y1 - view.y0) + 1e-9;
  json xs = {{"domain", {view.x0 - pad, view.x1 + pad}}, {"nice", false}, {"zero", false}};
  json ys = {{"domain", {view.y0 - pad, view.y1 + pad}}, {"nice", false}, {"zero", false}};
  layers.push_back(
      {{"data", {{"values", pts}}},
       {"mark", {{"type", "point"}, {"filled", true}, {"size", 60}, {"stroke", "white"}, {"strokeWidth", 0.8}}},
       {"encoding",
        {{"x", {{"field", "x"}, {"type", "quantitative"}, {"title", "x (" + u + ")"}, {"scale", xs}}},
         {"y", {{"field", "y"}, {"type", "quantitative"}, {"title", "y (" + u + ")"}, {"scale", ys}}},
         {"color", {{"field", "set"}, {"type", "nominal"}, {"title", "probes"},
                    {"scale", {{"domain", {"capture", "held out", "light"}}, {"range", {"#1f5fbf", "#e8590c", "#d62728"}}}}}},
         {"shape", {{"field", "set"}, {"type", "nominal"}, {"scale", {{"domain", {"capture", "held out", "light"}},
                                                                        {"range", {"circle", "diamond", "cross"}}}}}},
         {"tooltip", json::array({{{"field", "id"}}, {{"field", "x"}, {"format", ".1f"}},
                                  {{"field", "y"}, {"format", ".1f"}}, {{"field", "z"}, {"format", ".1f"}}})}}}});
  page.plot({{"width", 440},
             {"height", 440},
             {"title", opts.whiteboard ? "capture positions over the white board" : "capture positions"},
             {"layer", layers}});
  page.end_section();
}

struct FieldRun {
  std::string name;
  std::unique_ptr<IlluminationField> field;
  EvalSummary summary;
  std::vector<Image> predictions;  // one per held-out probe
};

void eval_section(Page& page, const Manifest& held, std::vector<FieldRun>& runs, const ReportOptions& opts) {
  // The same steps as evaluate_field (predict as `probe` does, probe_errors, summarise), keeping the
  // predictions for the images below.
  std::vector<Image> truths;
  std::vector<SphereMap> maps;
  for (const auto& e : held.probes) {
    if (e.image.empty()) throw Error(held.path.string() + ": probe " + e.id + ": no image to compare with");
    truths.push_back(read_image(e.image));
    maps.emplace_back(held.projection, truths.back().width, truths.back().height);
  }
  Progress progress("report: predict held-out probes", int64_t(runs.size() * held.probes.size()), opts.progress);
  for (auto& run : runs) {
    PredictOptions po;
    po.spp = opts.spp;
    po.seed = opts.seed;
    std::vector<ProbeErrors> errs;
    for (size_t i = 0; i < held.probes.size(); ++i) {
      const auto& e = held.probes[i];
      Image pred = predict_probe(*run.field, e.position, maps[i], e.world_from_camera, po);
      ProbeErrors pe = probe_errors(pred, truths[i], maps[i], e.world_from_camera);
      pe.id = e.id;
      errs.push_back(std::move(pe));
      run.predictions.push_back(std::move(pred));
      progress.advance();
    }
    run.summary = summarise(std::move(errs));
  }
  progress.done();

  page.section("Held-out evaluation",
               "The numbers of <code>probefield eval</code> for every field (lower is better): relative "
               "luminance errors over all pixels (total), over the light pixels (direct) and over 4x4 blocks "
               "away from them (indirect), and the pooled irradiance error for normals +Z, &plusmn;X, &plusmn;Y.");
  std::string t = "<table id=\"eval-table\"><tr><th class=\"l\">metric</th>";
  for (const auto& r : runs) t += "<th>" + html_escape(r.name) + "</th>";
  t += "</tr>\n";
  auto row = [&](const std::string& label, auto get) {
    t += "<tr><td class=\"l\">" + label + "</td>";
    for (const auto& r : runs) t += "<td>" + fmt_num(get(r.summary)) + "</td>";
    t += "</tr>\n";
  };
  row("total", [](const EvalSummary& s) { return std::optional<double>(s.total); });
  row("direct", [](const EvalSummary& s) { return s.direct; });
  row("indirect", [](const EvalSummary& s) { return std::optional<double>(s.indirect); });
  for (size_t k = 0; k < kIrradianceNormals.size(); ++k)
    row(std::string("irradiance ") + kIrradianceNormals[k],
        [k](const EvalSummary& s) { return std::optional<double>(s.irradiance[k]); });
  row("irradiance mean", [](const EvalSummary& s) { return std::optional<double>(s.irradiance_mean); });
  t += "</table>\n";
  page.html(t);
  // The eval --json documents, machine-readable, for scripts that read the report.
  json docs = json::object();
  for (const auto& r : runs) docs[r.name] = json::parse(eval_json(r.summary));
  page.html("<script id=\"eval-json\" type=\"application/json\">" + script_json(docs) + "</script>\n");

  json rows = json::array();
  std::vector<std::string> names;
  for (const auto& r : runs) {
    names.push_back(r.name);
    for (const auto& p : r.summary.probes) {
      rows.push_back({{"probe", p.id}, {"field", r.name}, {"metric", "total"}, {"error", p.total}});
      if (p.direct) rows.push_back({{"probe", p.id}, {"field", r.name}, {"metric", "direct"}, {"error", *p.direct}});
      rows.push_back({{"probe", p.id}, {"field", r.name}, {"metric", "indirect"}, {"error", p.indirect}});
    }
  }
  page.plot({{"data", {{"values", rows}}},
             {"title", "per held-out probe"},
             {"facet", {{"row", {{"field", "metric"}, {"type", "nominal"}, {"sort", {"total", "direct", "indirect"}},
                                 {"title", nullptr}}}}},
             {"resolve", {{"scale", {{"y", "independent"}}}}},
             {"spec",
              {{"width", 560},
               {"height", 130},
               {"mark", "bar"},
               {"encoding",
                {{"x", {{"field", "probe"}, {"type", "nominal"}, {"title", nullptr}}},
                 {"xOffset", {{"field", "field"}, {"type", "nominal"}, {"sort", names}}},
                 {"y", {{"field", "error"}, {"type", "quantitative"}, {"title", "relative error"}}},
                 {"color", {{"field", "field"}, {"type", "nominal"}, {"sort", names}}},
                 {"tooltip", json::array({{{"field", "probe"}}, {{"field", "field"}}, {{"field", "metric"}},
                                          {{"field", "error"}, {"format", ".4f"}}})}}}}}});
  page.end_section();

  // Truth | nonuniform | uniform | single, one exposure per row (the truth's) so brightness compares.
  page.section("Held-out probes", "Each row: the held-out truth and the fields' predictions at its position, "
                                  "tone-mapped with one exposure (the truth's median luminance at 0.25, sRGB).");
  std::vector<const FieldRun*> shown;
  for (const char* n : {"nonuniform", "uniform", "single"})
    for (const auto& r : runs)
      if (r.name == n) shown.push_back(&r);
  // PNG encoding of every image is independent: do it in parallel.
  const size_t cols = 1 + shown.size();
  std::vector<std::string> uris(held.probes.size() * cols);
  tbb::parallel_for(size_t(0), uris.size(), [&](size_t k) {
    size_t i = k / cols, j = k % cols;
    float scale = auto_exposure(truths[i]);
    uris[k] = png_data_uri(j == 0 ? truths[i] : shown[j - 1]->predictions[i], scale);
  });
  for (size_t i = 0; i < held.probes.size(); ++i) {
    const auto& e = held.probes[i];
    std::string h = "<h3>" + html_escape(e.id) +
                    fmt::format(" at ({:.1f}, {:.1f}, {:.1f})</h3>\n<div class=\"strip\">", e.position.x,
                                e.position.y, e.position.z);
    for (size_t j = 0; j < cols; ++j) {
      std::string cap = j == 0 ? "truth" : shown[j - 1]->name;
      if (j > 0) {
        const auto& pe = shown[j - 1]->summary.probes[i];
        cap += fmt::format(" &middot; total {:.3f}", pe.total);
      }
      h += "<figure><img alt=\"" + html_escape(e.id + " " + (j == 0 ? std::string("truth") : shown[j - 1]->name)) +
           "\" src=\"" + uris[i * cols + j] + "\"><figcaption>" + cap + "</figcaption></figure>";
    }
    h += "</div>\n";
    page.html(h);
  }
  page.end_section();
}

}  // namespace

std::string make_report_html(const ReportOptions& opts) {
  // The baselines come from the capture (loaded once); a .pfield adds its own field.
  OpenedField opened = open_field(opts.source, FieldRequest{default_field_for(opts.source), ""});
  std::shared_ptr<const Capture> cap = opened.capture;
  if (!cap) throw Error(opts.source.string() + ": the report needs the capture behind the field");

  std::optional<Manifest> held;
  if (opts.heldout) held = load_manifest(*opts.heldout, ManifestKind::Capture);

  Page page;
  page.html("<p class=\"intro\">source <code>" + html_escape(opts.source.string()) + "</code>" +
            (opts.heldout ? ", held out <code>" + html_escape(opts.heldout->string()) + "</code>" : std::string()) +
            ". Plots: Vega-Lite (hover for values; the &hellip; menu exports PNG/SVG).</p>\n");
  // A .pfield: its direct part as stored (lights, histogram, clusters).
  std::optional<PfieldMeta> meta;
  std::optional<DirectLight> direct;
  if (is_pfield_path(opts.source)) {
    PfieldReader rd(opts.source);
    meta = read_pfield_meta(rd);
    direct = read_pfield_direct(rd, meta->probes);
  }
  capture_section(page, *cap, held ? &*held : nullptr, direct ? &*direct : nullptr, opts);
  if (meta) {
    direct_sections(page, *cap, *meta, *direct, opts.progress);
    occluder_section(page, *cap, *meta, *direct);
    indirect_section(page, PfieldReader(opts.source), meta->units);
  }
  // The response of a bracketed capture: as the .pfield's META recorded it, or as merged just now.
  if (meta) response_section(page, meta->response, opts.source.string() + ": META response");
  else if (cap->manifest.extra.contains("merged_response"))
    response_section(page, cap->manifest.extra["merged_response"], opts.source.string() + ": merged response");

  if (opts.whiteboard) {
    const auto e = board_extent(opts, *cap);
    std::unique_ptr<IlluminationField> uniform = make_capture_field(cap, FieldRequest{"uniform", ""});
    std::vector<std::pair<std::string, const IlluminationField*>> fields;
    if (opened.field && default_field_for(opts.source) == "nonuniform") fields.emplace_back("nonuniform", opened.field.get());
    fields.emplace_back("uniform", uniform.get());
    stage_section(page, *cap, opts.whiteboard->string(), e, fields, opts.progress);
  }
  if (held) {
    std::vector<FieldRun> runs;
    if (opened.field && default_field_for(opts.source) == "nonuniform")
      runs.push_back({"nonuniform", std::move(opened.field), {}, {}});
    for (const char* n : {"uniform", "nearest", "single"})
      runs.push_back({n, make_capture_field(cap, FieldRequest{n, ""}), {}, {}});
    eval_section(page, *held, runs, opts);
  }
  return page.finish("probefield report: " + opts.source.filename().string());
}

}  // namespace pf
