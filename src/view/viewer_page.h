#pragma once
// `probefield view` and the page `probefield serve` answers at /: one self-contained HTML file that
// shows a field's scene in 3-D with three.js (inlined from third_party/three as data: modules behind
// an import map) and what a probe would see at a marker the user drags. The page loads nothing from
// the network; a served page fetches only its own server's /probe. See docs/viewer.md.
#include <filesystem>
#include <optional>
#include <string>

#include "field/field_factory.h"
#include "io/manifest.h"
#include "view/probe_grid.h"

namespace pf {

struct ViewerOptions {
  ProbeGridOptions grid;  // the static page's precomputed probes
  bool live = false;      // served: probes come from GET /probe, no grid is computed
  int live_width = 256;   // the served page's probe width (height = width / 2)
};

// source: the .pfield (or manifest) `opened` came from. Throws pf::Error on bad input.
std::string viewer_html(const std::filesystem::path& source, const OpenedField& opened, const Manifest* heldout,
                        const ViewerOptions& opts);

}  // namespace pf
