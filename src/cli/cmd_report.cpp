// probefield report SOURCE [--heldout HELD.json] [--whiteboard BOARD.exr] -o report.html
#include <spdlog/spdlog.h>

#include <chrono>

#include "cli/command.h"
#include "core/error.h"
#include "eval/report.h"
#include "io/atomic_file.h"

namespace pf::cli {
namespace {

struct ReportArgs {
  std::string source, heldout, whiteboard, extent, out;
  int spp = 0;
  uint64_t seed = 0;
};

int run_report(const ReportArgs& a) {
  auto t0 = std::chrono::steady_clock::now();
  ReportOptions o;
  o.source = a.source;
  if (!a.heldout.empty()) o.heldout = a.heldout;
  if (!a.whiteboard.empty()) o.whiteboard = a.whiteboard;
  if (!a.extent.empty()) {
    if (a.whiteboard.empty()) throw Error("report: --whiteboard-extent needs --whiteboard");
    auto v = parse_list(a.extent, "--whiteboard-extent", 4);
    if (!(v[2] > v[0] && v[3] > v[1]))
      throw Error("--whiteboard-extent: expected X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0, got \"" + a.extent + "\"");
    o.whiteboard_extent = std::array<double, 4>{v[0], v[1], v[2], v[3]};
  }
  o.spp = a.spp;
  o.seed = a.seed;
  o.progress = true;
  std::string html = make_report_html(o);
  write_text_atomically(a.out, html);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("wrote {} ({:.1f} MB) in {:.2f} s", a.out, html.size() / 1e6, s);
  return 0;
}

Registrar register_report("report", "write one self-contained HTML page: capture, lights, held-out scores and images",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<ReportArgs>();
                sub.add_option("source", a->source, "field (.pfield) or capture manifest (.json)")->required();
                sub.add_option("--heldout", a->heldout, "held-out probes (manifest JSON with images): eval tables and images");
                sub.add_option("--whiteboard", a->whiteboard, "top-down image of a white board on the stage (EXR/HDR)");
                sub.add_option("--whiteboard-extent", a->extent,
                               "X0,Y0,X1,Y1 the board covers, capture units (default: the probes' bounding rectangle)");
                sub.add_option("--spp", a->spp, "samples per pixel of the predictions (default: each field's)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--seed", a->seed, "random seed for the predictions");
                sub.add_option("-o,--output", a->out, "output HTML file")->required();
                return [a] { return run_report(*a); };
              });

}  // namespace
}  // namespace pf::cli
