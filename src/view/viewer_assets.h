#pragma once
// The text files `probefield view` inlines into its page: three.js from third_party/three
// ("three.core.js", "three.module.js", "OrbitControls.js") and the viewer's own "viewer.js" and
// "viewer.css" (src/view), compiled into the library by cmake/report_assets.cmake so the page needs
// no files at run time and no network.
#include <string_view>

namespace pf {

// Throws pf::Error for a name that was not embedded.
std::string_view viewer_asset(std::string_view name);

}  // namespace pf
