#include "eval/report_response.h"

#include <cmath>

#include "capture/response.h"

namespace pf::report {

json response_plot_rows(const json& response, const std::string& where) {
  const ResponseCurve c = ResponseCurve::from_json(response, where);
  static const char* names[3] = {"red", "green", "blue"};
  json rows = json::array();
  for (int ch = 0; ch < 3; ++ch)
    for (size_t k = 0; k < c.knots.size(); ++k) {
      json r = {{"code", c.knots[k]}, {"channel", names[ch]}, {"g", c.log[ch][k]}};
      if (k < c.observations.size()) r["observations"] = c.observations[k];
      rows.push_back(std::move(r));
    }
  return rows;
}

void response_section(Page& page, const json& response, const std::string& where) {
  if (response.is_null()) return;
  const ResponseCurve c = ResponseCurve::from_json(response, where);
  std::string noise = "no noise model (the merge used hat x exposure-time weights)";
  if (!c.noise.empty())
    noise = fmt::format("noise model ({}): gain {:.4g} e-/linear code, read noise {:.3g} linear codes, relative floor "
                        "{:.3g}, code noise {:.3g} codes (the capture's model; each probe was weighted by its own fit)",
                        html_escape(c.noise.source), c.noise.gain, c.noise.read_noise, c.noise.relative, c.noise.code_noise);
  page.section("Camera response",
               fmt::format("The response the HDR probes were merged with ({}-bit codes, solver {}, {} knots): "
                           "g(z) = ln f<sup>-1</sup>(z) per channel, in the curve's own scale (green's middle code "
                           "at 0). {}.",
                           c.bits, html_escape(c.solver.empty() ? std::string("unknown") : c.solver), c.knots.size(),
                           noise));
  json tooltip = json::array({{{"field", "channel"}}, {{"field", "code"}, {"format", ".0f"}},
                              {{"field", "g"}, {"format", ".4f"}}});
  if (!c.observations.empty()) tooltip.push_back({{"field", "observations"}});
  page.plot({{"width", 520},
             {"height", 300},
             {"title", "camera response: ln f^-1 per channel"},
             {"data", {{"values", response_plot_rows(response, where)}}},
             {"mark", {{"type", "line"}, {"strokeWidth", 1.5}}},
             {"encoding",
              {{"x", {{"field", "code"}, {"type", "quantitative"}, {"title", "code z"},
                      {"scale", {{"domain", json::array({0, c.max_code()})}}}}},
               {"y", {{"field", "g"}, {"type", "quantitative"}, {"title", "g(z) = ln exposure"}}},
               {"color", {{"field", "channel"}, {"type", "nominal"},
                          {"scale", {{"domain", json::array({"red", "green", "blue"})},
                                     {"range", json::array({"#d62728", "#2ca02c", "#1f77b4"})}}}}},
               {"tooltip", tooltip}}}});
  page.end_section();
}

}  // namespace pf::report
