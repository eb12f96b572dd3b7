// probefield demo [-o DIR]: simulate a capture of a built-in scene and relight virtual objects with
// every field, beside the ground truth.
#include <fmt/format.h>

#include "cli/command.h"
#include "render/demo.h"

namespace pf::cli {
namespace {

int run_demo_command(const render::DemoOptions& o) {
  auto res = render::run_demo(o);
  fmt::print("capture:      {}\n", res.capture.string());
  fmt::print("ground truth: {}\n", res.truth.string());
  if (!res.pfield.empty()) fmt::print("field:        {}\n", res.pfield.string());
  fmt::print("side by side: {}\n", res.side_by_side.string());
  fmt::print("{:<12} {:>9} {:>11} {:>8}\n", "field", "rel RMSE", "mean ratio", "time s");
  for (const auto& f : res.fields) {
    if (f.available)
      fmt::print("{:<12} {:>9.3f} {:>11.3f} {:>8.1f}{}\n", f.name, f.rel_rmse, f.mean_ratio, f.seconds,
                 f.build_seconds > 0 ? fmt::format("  (+ build {:.1f} s)", f.build_seconds) : std::string());
    else
      fmt::print("{:<12} skipped: {}\n", f.name, f.note);
  }
  fmt::print("demo done in {:.1f} s\n", res.seconds);
  return 0;
}

Registrar register_demo("demo", "simulate a capture of a built-in scene and relight virtual objects with every field",
              [](CLI::App& sub) -> Runner {
                auto o = std::make_shared<render::DemoOptions>();
                sub.add_option("-o,--output", o->out_dir, "output folder (default probefield_demo)");
                sub.add_option("--spp", o->spp, "samples per pixel of the field renders (default 256)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--seed", o->seed, "random seed");
                return [o] { return run_demo_command(*o); };
              });

}  // namespace
}  // namespace pf::cli
