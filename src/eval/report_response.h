#pragma once
// The report's section on the camera response a field was built with: when the capture came from
// brackets, `merge` records the response (with its noise model) in the manifest it hands on, and
// `build` keeps it in the .pfield's META ("response", capture/response.h's JSON). The section plots
// ln f^-1 per channel against the code and lists the noise model.
#include <nlohmann/json.hpp>

#include "eval/report_page.h"

namespace pf::report {

// `response`: the JSON of a ResponseCurve, or null (no section). `where` names it in errors.
void response_section(Page& page, const nlohmann::json& response, const std::string& where);

// The Vega-Lite data rows of the plot: {code, channel, g, observations?} per channel and code (8-bit:
// every code; 16-bit: the knots).
nlohmann::json response_plot_rows(const nlohmann::json& response, const std::string& where);

}  // namespace pf::report
