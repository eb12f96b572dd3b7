// probefield simulate SCENE (--grid NxM | --positions FILE.json) --stage X0,X1,Y0,Y1 --height Z
//   --size WxH -o DIR [--heldout K] [--whiteboard] [--spp N] [--direct-only] [--relight]
// Built-in scenes (builtin:NAME, `simulate --list`) default to their own stage, height and grid.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "cli/command.h"
#include "core/error.h"
#include "io/manifest.h"
#include "render/relight_layout.h"
#include "render/scene_registry.h"
#include "render/scene_source.h"
#include "render/simulate.h"

namespace pf::cli {
namespace {

struct SimulateArgs {
  std::string scene, grid, positions, stage, size = "256x128", out, relight_size = "320x240";
  double height = 0;
  int heldout = 0, spp = 16, whiteboard_spp = 64, whiteboard_size = 256, max_depth = 4, relight_spp = 1024;
  bool whiteboard = false, direct_only = false, shared_noise = false, list = false, relight = false;
  uint64_t seed = 1;
  CLI::Option* height_opt = nullptr;
};

void print_list() {
  fmt::print("{:<24} {:<18} {:>5} {:>5}  {}\n", "scene", "stage (mm)", "z", "grid", "what");
  for (const auto& s : render::builtin_scenes()) {
    const auto& l = s.layout;
    fmt::print("{:<24} {:<18} {:>5} {:>5}  {}\n", "builtin:" + s.name, fmt::format("{},{},{},{}", l.x0, l.x1, l.y0, l.y1),
               l.height, fmt::format("{}x{}", l.grid_nx, l.grid_ny), s.summary);
  }
}

// The layout: options given win; a built-in scene fills in the rest from its registry entry.
void set_layout(const SimulateArgs& a, const render::BuiltinScene* builtin, render::SimulateOptions* o) {
  if (!a.grid.empty() && !a.positions.empty()) throw Error("simulate: give only one of --grid and --positions");
  if (!builtin && (a.grid.empty() == a.positions.empty()))
    throw Error("simulate: give exactly one of --grid and --positions");
  if (!builtin && (a.stage.empty() || a.height_opt->count() == 0))
    throw Error("simulate: " + a.scene + ": a glTF scene needs --stage and --height");
  if (builtin) {
    const auto& l = builtin->layout;
    o->x0 = l.x0, o->x1 = l.x1, o->y0 = l.y0, o->y1 = l.y1, o->height = l.height;
    o->grid_nx = l.grid_nx, o->grid_ny = l.grid_ny;
    o->floor_z = builtin->floor_z;
    o->room = builtin->room;
  }
  if (!a.grid.empty()) parse_size(a.grid, "--grid", &o->grid_nx, &o->grid_ny);
  if (!a.positions.empty()) {
    Manifest m = load_manifest(a.positions, ManifestKind::Positions);
    if (m.probes.empty()) throw Error(a.positions + ": no positions");
    for (auto e : m.probes) {
      e.position = e.position * m.mm_per_unit;  // simulate works in mm
      o->positions.push_back(e);
    }
  }
  if (!a.stage.empty()) {
    auto st = parse_list(a.stage, "--stage", 4);
    o->x0 = st[0], o->x1 = st[1], o->y0 = st[2], o->y1 = st[3];
  }
  if (a.height_opt->count() > 0) o->height = a.height;
}

int run_simulate(const SimulateArgs& a) {
  if (a.list) {
    print_list();
    return 0;
  }
  if (a.scene.empty() || a.out.empty()) throw Error("simulate: give SCENE and -o DIR (or --list)");
  const render::BuiltinScene* builtin =
      render::is_builtin_source(a.scene) ? &render::builtin_scene_from_source(a.scene) : nullptr;
  if (a.relight && !builtin) throw Error("simulate: --relight needs a built-in scene (builtin:NAME)");
  render::SimulateOptions o;
  o.out_dir = a.out;
  set_layout(a, builtin, &o);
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
  if (a.relight) {
    render::RelightFolderOptions ro;
    ro.dir = o.out_dir / "relight";
    parse_size(a.relight_size, "--relight-size", &ro.width, &ro.height);
    ro.spp = a.relight_spp;
    ro.max_depth = a.max_depth;
    ro.seed = a.seed;
    const auto layout = render::RelightLayout::around(0.5 * (o.x0 + o.x1), 0.5 * (o.y0 + o.y1), o.height);
    o.truth_extra["relight"] = render::write_relight_folder(*builtin, layout, ro);
  }
  render::Scene scene;
  render::load_scene_source(a.scene, &scene);
  scene.commit();
  auto res = render::simulate_capture(scene, o);
  fmt::print("{}\n", res.manifest.string());
  return 0;
}

Registrar register_simulate("simulate", "render a synthetic capture (equirect probes, held-out probes, white board, truth) of a scene",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<SimulateArgs>();
                sub.add_option("scene", a->scene,
                               "glTF scene (metres, Y-up) or builtin:NAME (--list: " + render::builtin_scene_names(", ") + ")");
                sub.add_flag("--list", a->list, "list the built-in scenes with their stage, height and grid, and exit");
                sub.add_option("--grid", a->grid, "NxM probes over the stage (ids p + iy*N + ix, x fastest from X0,Y0; built-in default: the scene's)");
                sub.add_option("--positions", a->positions, "positions file (manifest JSON without images)");
                sub.add_option("--stage", a->stage, "X0,X1,Y0,Y1 in mm (built-in default: the scene's)");
                a->height_opt = sub.add_option("--height", a->height, "z of the probe plane in mm (built-in default: the scene's)");
                sub.add_option("--size", a->size, "probe WxH (equirect, default 256x128)");
                sub.add_option("-o,--output", a->out, "output folder");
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
                sub.add_flag("--relight", a->relight,
                             "also write DIR/relight/ (built-in scenes): virtual spheres on a ground square as glTF, "
                             "camera.json and the truth render of them inserted into the scene");
                sub.add_option("--relight-spp", a->relight_spp, "samples per pixel of the relight truth (default 1024)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--relight-size", a->relight_size, "relight truth WxH (default 320x240)");
                return [a] { return run_simulate(*a); };
              });

}  // namespace
}  // namespace pf::cli
