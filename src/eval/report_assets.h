#pragma once
// The JavaScript that `probefield report` inlines into its page (Vega, Vega-Lite, vega-embed from
// third_party/vega), compiled into the library by cmake/report_assets.cmake so the report needs no
// files at run time and no network.
#include <string_view>

namespace pf {

// "vega.min.js", "vega-lite.min.js" or "vega-embed.min.js"; throws pf::Error for another name.
std::string_view report_asset(std::string_view name);

}  // namespace pf
