#include "view/viewer_page.h"

#include <cmath>

#include "core/error.h"
#include "eval/report.h"
#include "eval/report_page.h"
#include "view/scene_document.h"
#include "view/viewer_assets.h"

namespace pf {
namespace {
using json = nlohmann::json;

std::string data_module(std::string_view js) {
  return "data:text/javascript;base64," + base64_encode(reinterpret_cast<const unsigned char*>(js.data()), js.size());
}

// three.module.js imports './three.core.js', a relative specifier that cannot resolve from a data:
// URL; it is renamed to the bare 'three/core', which the import map resolves. The files in
// third_party/three stay byte-identical to the npm package (their checksums).
std::string import_map() {
  std::string module(viewer_asset("three.module.js"));
  const std::string from = "from './three.core.js'", to = "from 'three/core'";
  int replaced = 0;
  for (size_t at = module.find(from); at != std::string::npos; at = module.find(from, at + to.size()))
    module.replace(at, from.size(), to), ++replaced;
  if (replaced == 0) throw Error("view: three.module.js no longer imports './three.core.js' (third_party/three changed)");
  json map = {{"imports",
               {{"three", data_module(module)},
                {"three/core", data_module(viewer_asset("three.core.js"))},
                {"three/addons/controls/OrbitControls.js", data_module(viewer_asset("OrbitControls.js"))}}}};
  return "<script type=\"importmap\">" + map.dump() + "</script>\n";
}

std::string checked_script(std::string_view js, const char* name) {
  if (js.find("</script") != std::string_view::npos) throw Error(std::string("view: ") + name + " contains </script");
  return std::string(js);
}

constexpr const char* kBody = R"(<div id="app">
<div id="view3d"><canvas id="scene"></canvas><div id="hint">drag: orbit &middot; right-drag: pan &middot; wheel: zoom &middot; drag the magenta marker to move the probe &middot; click a light to select it</div></div>
<aside>
<h1>%TITLE%</h1>
<p class="note">%INTRO%</p>
<div class="controls">
<label>exposure <input type="range" id="exposure" min="-12" max="8" step="0.1"> <span id="exposure-value"></span> stops</label>
<div class="toggles"><label><input type="checkbox" id="show-mesh" checked> bounding mesh</label><label><input type="checkbox" id="show-plane" checked> capture plane</label><label><input type="checkbox" id="show-probes" checked> probes</label><label><input type="checkbox" id="show-occluders" checked> occluders</label><label><input type="checkbox" id="show-samples"> light samples</label></div>
</div>
<h2>What a probe would see</h2>
<canvas id="panorama"></canvas>
<p id="probe-info"></p>
<label class="note">height above the capture plane <input type="range" id="height"></label>
<p class="note">%PROBE_NOTE%</p>
<h2>Lights</h2>
<table id="lights-table"><thead><tr><th>#</th><th>position</th><th>height</th><th>hull area</th><th>power (RGB)</th><th>share</th><th>rays</th><th>points</th><th>probes</th><th>normal</th></tr></thead><tbody></tbody></table>
<p class="note">%LIGHTS_NOTE%</p>
</aside></div>
)";

std::string replace_all(std::string s, const std::string& key, const std::string& value) {
  for (size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size())) s.replace(at, key.size(), value);
  return s;
}

std::string body_html(const std::filesystem::path& source, const json& doc, const json& view) {
  const std::string u = report::html_escape(doc["units"].get<std::string>());
  std::string intro = fmt::format("<code>{}</code>: {} probes{}, {} lights, {}; units {}, +Z up.",
                                  report::html_escape(source.filename().string()), doc["probes"].size(),
                                  doc["heldout"].empty() ? "" : fmt::format(" (+{} held out, orange)", doc["heldout"].size()),
                                  doc["lights"].size(),
                                  doc["mesh"].is_null() ? "no bounding mesh"
                                                        : "bounding mesh: " + doc["mesh"]["kind"].get<std::string>(),
                                  u);
  std::string probe;
  if (view["mode"] == "live")
    probe = fmt::format("Live: each position is predicted by the server (GET /probe, {}x{}), as "
                        "<code>probefield probe</code> would.", view["width"].get<int>(), view["height"].get<int>());
  else
    probe = fmt::format("Static page: predictions precomputed at {}x{}x{} grid points over the stage and heights up to "
                        "{:.0f} {} ({}x{}, {} samples per pixel each), interpolated trilinearly between them; sharp lights "
                        "cross-fade between nodes. <code>probefield serve</code> gives exact probes at any position.",
                        view["grid"]["nu"].get<int>(), view["grid"]["nv"].get<int>(), view["grid"]["nh"].get<int>(),
                        view["h"][1].get<double>(), u, view["width"].get<int>(), view["height"].get<int>(),
                        view["grid"]["spp"].get<int>());
  std::string lights =
      "Sorted by power (luminance). Each light is drawn as its extent polygon on its plane when the field records one, "
      "otherwise as a disc of its hull area facing the capture plane; the arrow shows the side it shines on; colour and "
      "bead size follow its power.";
  std::string b = replace_all(kBody, "%TITLE%", "probefield view: " + report::html_escape(source.filename().string()));
  b = replace_all(b, "%INTRO%", intro);
  b = replace_all(b, "%PROBE_NOTE%", probe);
  return replace_all(b, "%LIGHTS_NOTE%", lights);
}
}  // namespace

std::string viewer_html(const std::filesystem::path& source, const OpenedField& opened, const Manifest* heldout,
                        const ViewerOptions& opts) {
  if (!opened.capture) throw Error(source.string() + ": the viewer needs the capture behind the field");
  if (!opened.field) throw Error(source.string() + ": no field to predict probes with");
  json doc = scene_document(source, *opened.capture, heldout);
  std::vector<double> heights;
  for (const auto& l : doc["lights"]) heights.push_back(l["height"].get<double>());
  ProbeGridOptions go = opts.grid;
  if (opts.live) go.width = opts.live_width, go.height = opts.live_width / 2;
  ProbeGridSpec spec = probe_grid_spec(stage_of(*opened.capture), heights, go);
  json view = {{"mode", opts.live ? "live" : "grid"}, {"width", spec.width}, {"height", spec.height},
               {"u", {spec.u0, spec.u1}}, {"v", {spec.v0, spec.v1}}, {"h", {spec.h0, spec.h1}}};
  if (!opts.live) view["grid"] = probe_grid_json(*opened.field, opened.capture->plane, spec, go);
  doc["probe_view"] = view;
  // One exposure for the mesh and the probes, so their brightness compares: the mesh texture's
  // median at 0.25, or the captured probes' when there is no mesh.
  doc["exposure"] = doc["mesh"].is_null() ? std::log2(auto_exposure(opened.capture->probes.front().image.to_image(), 0.25f))
                                          : doc["mesh"]["exposure"].get<double>();
  doc["exposure"] = std::round(doc["exposure"].get<double>() * 10) / 10;

  const std::string connect = opts.live ? "'self'" : "'none'";
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
  out += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data: blob:; "
         "style-src 'unsafe-inline'; script-src 'unsafe-inline' data:; connect-src " + connect + "\">\n";
  out += "<title>probefield view: " + report::html_escape(source.filename().string()) + "</title>\n";
  out += "<style>\n" + std::string(viewer_asset("viewer.css")) + "</style>\n";
  out += import_map();
  out += "</head><body>\n" + body_html(source, doc, view);
  out += "<script id=\"scene-data\" type=\"application/json\">" + report::script_json(doc) + "</script>\n";
  out += "<script type=\"module\">\n" + checked_script(viewer_asset("viewer.js"), "viewer.js") + "</script>\n";
  out += "</body></html>\n";
  return out;
}

}  // namespace pf
