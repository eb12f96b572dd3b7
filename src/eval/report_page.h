#pragma once
// The page `probefield report` writes: HTML sections and the Vega-Lite specifications they show
// (internal to src/eval/report*.cpp).
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "eval/report_assets.h"

namespace pf::report {
using json = nlohmann::json;

inline std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// JSON inside <script>: "</" would end the element early.
inline std::string script_json(const json& j) {
  std::string s = j.dump();
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<' && i + 1 < s.size() && s[i + 1] == '/') out += "<\\", ++i, out += '/';
    else out += s[i];
  }
  return out;
}

inline std::string fmt_num(std::optional<double> v) {
  if (!v) return "&mdash;";
  return fmt::format("{:.4f}", *v);
}

// Collects the page: sections of HTML and the Vega-Lite specifications they reference.
class Page {
 public:
  void section(const std::string& title, const std::string& intro = "") {
    body_ += "<section><h2>" + html_escape(title) + "</h2>\n";
    if (!intro.empty()) body_ += "<p class=\"intro\">" + intro + "</p>\n";
  }
  void end_section() { body_ += "</section>\n"; }
  void html(const std::string& h) { body_ += h; }
  void plot(json spec) {
    spec["$schema"] = "https://vega.github.io/schema/vega-lite/v6.json";  // an identifier, never fetched
    const std::string id = "plot" + std::to_string(plots_.size());
    body_ += "<div class=\"plot\" id=\"" + id + "\"></div>\n";
    plots_.push_back({{"id", id}, {"spec", std::move(spec)}});
  }
  std::string finish(const std::string& title) const {
    std::string out;
    out += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
    out += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
           "style-src 'unsafe-inline'; script-src 'unsafe-inline' 'unsafe-eval'\">\n";
    out += "<title>" + html_escape(title) + "</title>\n<style>\n" + kStyle + "</style>\n";
    for (const char* name : {"vega.min.js", "vega-lite.min.js", "vega-embed.min.js"}) {
      out += "<script>";
      out += report_asset(name);
      out += "\n</script>\n";
    }
    out += "</head><body>\n<h1>" + html_escape(title) + "</h1>\n" + body_;
    out += "<script id=\"plots\" type=\"application/json\">" + script_json(json(plots_)) + "</script>\n";
    out += R"(<script>
(function () {
  var plots = JSON.parse(document.getElementById("plots").textContent);
  var pending = plots.map(function (p) {
    return vegaEmbed("#" + p.id, p.spec, {renderer: "svg", actions: {export: true, source: false, compiled: false, editor: false}});
  });
  Promise.all(pending).then(function () { document.body.setAttribute("data-plots", "done"); },
    function (err) { console.error("report plot failed: " + err); document.body.setAttribute("data-plots", "failed"); });
})();
</script>
</body></html>
)";
    return out;
  }

 private:
  static constexpr const char* kStyle = R"(body { font-family: sans-serif; margin: 1.5em 2em; color: #222; background: #fff; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .5em 0; } td, th { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
.intro { color: #555; max-width: 60em; } .plot { margin: .5em 0 1em 0; }
.strip { display: flex; gap: .5em; align-items: flex-start; margin-bottom: .6em; flex-wrap: wrap; }
.strip figure { margin: 0; } .strip figcaption { font-size: .8em; color: #444; text-align: center; }
.strip img { width: 256px; image-rendering: auto; border: 1px solid #ddd; display: block; }
.strip img.wide { width: 520px; }
)";
  std::string body_;
  std::vector<json> plots_;
};

}  // namespace pf::report
