#pragma once
// The Blender rig script `probefield export --blender` writes (src/export/probefield_rig.py),
// compiled into the library by cmake/report_assets.cmake so the CLI needs no files at run time.
#include <string_view>

namespace pf {

// Throws pf::Error for a name that was not embedded.
std::string_view export_asset(std::string_view name);

}  // namespace pf
