// probefield view FIELD.pfield [--heldout HELD.json] [--grid NUxNVxNH] [--grid-size WxH] [--grid-spp N] -o view.html
#include <spdlog/spdlog.h>

#include <chrono>

#include "cli/command.h"
#include "core/error.h"
#include "io/atomic_file.h"
#include "view/viewer_page.h"

namespace pf::cli {
namespace {

struct ViewArgs {
  std::string source, heldout, grid = "9x9x3", size = "128x64", out;
  int spp = 4;
};

void parse_grid(const std::string& text, ProbeGridOptions* g) {
  int n[3] = {0, 0, 0};
  if (std::sscanf(text.c_str(), "%dx%dx%d", &n[0], &n[1], &n[2]) != 3 ||
      text != std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" + std::to_string(n[2]))
    throw Error("--grid: expected NUxNVxNH (e.g. 9x9x3), got \"" + text + "\"");
  g->nu = n[0], g->nv = n[1], g->nh = n[2];
}

int run_view(const ViewArgs& a) {
  auto t0 = std::chrono::steady_clock::now();
  ViewerOptions o;
  parse_grid(a.grid, &o.grid);
  parse_size(a.size, "--grid-size", &o.grid.width, &o.grid.height);
  o.grid.spp = a.spp;
  o.grid.progress = true;
  OpenedField opened = open_field(a.source, FieldRequest{default_field_for(a.source), ""});
  std::optional<Manifest> held;
  if (!a.heldout.empty()) held = load_manifest(a.heldout, ManifestKind::Positions);
  std::string html = viewer_html(a.source, opened, held ? &*held : nullptr, o);
  write_text_atomically(a.out, html);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("wrote {} ({:.1f} MB) in {:.2f} s", a.out, html.size() / 1e6, s);
  return 0;
}

Registrar register_view("view", "write one self-contained 3-D viewer page: lights, mesh, probes, what a probe would see",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<ViewArgs>();
                sub.add_option("source", a->source, "field (.pfield) or capture manifest (.json)")->required();
                sub.add_option("--heldout", a->heldout, "held-out positions (manifest JSON) to show");
                sub.add_option("--grid", a->grid, "precomputed probe grid over the stage, NUxNVxNH (default 9x9x3)");
                sub.add_option("--grid-size", a->size, "size of each precomputed probe, WxH (default 128x64)");
                sub.add_option("--grid-spp", a->spp, "samples per pixel of each precomputed probe (default 4)")
                    ->check(CLI::Range(1, 1024));
                sub.add_option("-o,--output", a->out, "output HTML file")->required();
                return [a] { return run_view(*a); };
              });

}  // namespace
}  // namespace pf::cli
