// probefield simulate SCENE (--grid NxM | --positions FILE.json) --stage X0,X1,Y0,Y1 --height Z
//   --size WxH -o DIR [--heldout K] [--whiteboard] [--spp N] [--direct-only]
#include <spdlog/spdlog.h>

#include "cli/command.h"
#include "core/error.h"
#include "io/manifest.h"
#include "render/scene_source.h"
#include "render/simulate.h"

namespace pf::cli {
namespace {

struct SimulateArgs {
  std::string scene, grid, positions, stage, size, out;
  double height = 0;
  int heldout = 0, spp = 16, whiteboard_spp = 64, whiteboard_size = 256, max_depth = 4;
  bool whiteboard = false, direct_only = false, shared_noise = false;
  uint64_t seed = 1;
};

int run_simulate(const SimulateArgs& a) {
  if (a.grid.empty() == a.positions.empty()) throw Error("simulate: give exactly one of --grid and --positions");
  render::SimulateOptions o;
  o.out_dir = a.out;
  if (!a.grid.empty()) parse_size(a.grid, "--grid", &o.grid_nx, &o.grid_ny);
  if (!a.positions.empty()) {
    Manifest m = load_manifest(a.positions, ManifestKind::Positions);
    if (m.probes.empty()) throw Error(a.positions + ": no positions");
    for (auto e : m.probes) {
      e.position = e.position * m.mm_per_unit;  // simulate works in mm
      o.positions.push_back(e);
    }
  }
  auto st = parse_list(a.stage, "--stage", 4);
  o.x0 = st[0], o.x1 = st[1], o.y0 = st[2], o.y1 = st[3];
  o.height = a.height;
  parse_size(a.size, "--size", &o.width, &o.height_px);
  o.heldout = a.heldout;
  o.whiteboard = a.whiteboard;
  o.whiteboard_size = a.whiteboard_size;
  o.whiteboard_spp = a.whiteboard_spp;
  o.spp = a.spp;
  o.max_depth = a.max_depth;
  o.direct_only = a.direct_only;
  o.seed = a.seed;
  o.shared_noise = a.shared_noise;
  o.notes = "simulated from " + a.scene;
  render::Scene scene;
  render::load_scene_source(a.scene, &scene);
  scene.commit();
  auto res = render::simulate_capture(scene, o);
  fmt::print("{}\n", res.manifest.string());
  return 0;
}

Registrar reg("simulate", "render a synthetic capture (equirect probes, held-out probes, white board, truth) of a scene",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<SimulateArgs>();
                sub.add_option("scene", a->scene, "glTF scene (metres, Y-up) or builtin:two_lights | builtin:demo")->required();
                sub.add_option("--grid", a->grid, "NxM probes over the stage (ids p + iy*N + ix, x fastest from X0,Y0)");
                sub.add_option("--positions", a->positions, "positions file (manifest JSON without images)");
                sub.add_option("--stage", a->stage, "X0,X1,Y0,Y1 in mm")->required();
                sub.add_option("--height", a->height, "z of the probe plane in mm")->required();
                sub.add_option("--size", a->size, "probe WxH (equirect)")->required();
                sub.add_option("-o,--output", a->out, "output folder")->required();
                sub.add_option("--heldout", a->heldout, "held-out probes at random stage positions")->check(CLI::NonNegativeNumber);
                sub.add_flag("--whiteboard", a->whiteboard, "also render the white-board irradiance image");
                sub.add_option("--whiteboard-size", a->whiteboard_size, "white-board pixels across the stage (default 256)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--whiteboard-spp", a->whiteboard_spp, "white-board samples per pixel (default 64)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--spp", a->spp, "samples per probe pixel (default 16)")->check(CLI::PositiveNumber);
                sub.add_option("--max-depth", a->max_depth, "bounces after the first hit (default 4)")->check(CLI::NonNegativeNumber);
                sub.add_flag("--direct-only", a->direct_only, "direct light only (max depth 0)");
                sub.add_option("--seed", a->seed, "random seed (default 1)");
                sub.add_flag("--shared-noise", a->shared_noise,
                             "every probe draws the same per-pixel random numbers (noise repeats across probes, like one-seed renders)");
                return [a] { return run_simulate(*a); };
              });

}  // namespace
}  // namespace pf::cli
