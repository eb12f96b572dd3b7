// probefield bench-plan SCENE -o DIR [--n 7,9]: capture plans against the regular grid, scored by the
// stage-irradiance error of probes path-traced at the planned positions (issue 6's measure):
// each probe's upward irradiance (sum W Y max(0, w_z)), interpolated over the Delaunay triangulation
// of the positions, against the simulated white board at every board pixel.
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <sstream>

#include "capture/plan.h"
#include "cli/command.h"
#include "core/error.h"
#include "core/rng.h"
#include "eval/metrics.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "io/manifest.h"
#include "render/scene.h"
#include "render/scene_registry.h"
#include "render/simulate.h"

namespace pf::cli {
namespace {
namespace fs = std::filesystem;
using render::Scene;

struct BenchArgs {
  std::string scene, out, ns = "7,9", size = "128x64", methods = "grid,greedy,adaptive";
  int spp = 32, board_spp = 64, board_size = 256;
  bool json_out = false;
};

std::vector<int> parse_ints(const std::string& text, const std::string& opt) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      out.push_back(std::stoi(item));
    } catch (...) {
      throw Error(opt + ": expected comma-separated integers, got \"" + text + "\"");
    }
    if (out.back() < 2) throw Error(opt + ": grid sides must be >= 2");
  }
  return out;
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// Upward irradiance of every probe of a manifest.
std::vector<double> probe_up_irradiance(const Manifest& m, std::vector<Vec2>* pos) {
  std::vector<double> out;
  for (const auto& e : m.probes) {
    Image img = read_image(e.image);
    SphereMap map(m.projection, img.width, img.height);
    out.push_back(probe_irradiance(img, map, e.world_from_camera)[0]);
    pos->push_back({e.position.x, e.position.y});
  }
  return out;
}

int run_bench(const BenchArgs& a) {
  const auto ns = parse_ints(a.ns, "--n");
  const auto methods = split(a.methods);
  int w = 0, h = 0;
  parse_size(a.size, "--size", &w, &h);
  const fs::path out(a.out);
  fs::create_directories(out);
  nlohmann::json report = {{"scene", a.scene}, {"probe_size", a.size}, {"spp", a.spp}, {"results", nlohmann::json::array()}};

  // A data folder (e.g. ../shared/data/two_lights): its board and grid probes only; plans are
  // scored with the board's own values (no probes exist at planned positions).
  const bool data = fs::is_directory(a.scene);
  // A built-in scene brings its stage (every one so far: [-250, 250]^2 at z = 0, as bench-plan had).
  Stage stage{-250, 250, -250, 250};
  Scene scene;
  if (!data) {
    if (!render::is_builtin_source(a.scene))
      throw Error("bench-plan: unknown scene \"" + a.scene + "\" (builtin:NAME or a data folder; builtin: " +
                  render::builtin_scene_names(", ") + ")");
    const render::BuiltinScene& b = render::builtin_scene_from_source(a.scene);
    if (b.layout.height != 0) throw Error("bench-plan: " + a.scene + ": planning assumes the capture plane z = 0");
    stage = Stage{b.layout.x0, b.layout.x1, b.layout.y0, b.layout.y1};
    b.build(&scene);
    scene.commit();
  }
  render::SimulateOptions so;
  so.x0 = stage.x0, so.x1 = stage.x1, so.y0 = stage.y0, so.y1 = stage.y1;
  so.width = w, so.height_px = h, so.spp = a.spp, so.whiteboard_spp = a.board_spp, so.whiteboard_size = a.board_size;

  fs::path board_file;
  if (data) {
    board_file = fs::path(a.scene) / "whiteboard.exr";
  } else if (fs::exists(out / "board" / "whiteboard.exr")) {
    board_file = out / "board" / "whiteboard.exr";  // reused: the scene is fixed
  } else {
    render::SimulateOptions bo = so;
    bo.out_dir = out / "board";
    bo.positions = {ProbeEntry{"unused", Vec3(0, 0, 0), {}, {}, Mat3::identity()}};
    bo.width = 2, bo.height_px = 1, bo.spp = 1;
    bo.whiteboard = true;
    board_file = render::simulate_capture(scene, bo).whiteboard;
  }
  const Board board = board_from_image(read_image(board_file), stage);

  // The board's own pixel noise puts a floor under every plan's error; the error against the
  // denoised board (same smoothing as the planner) is shown beside it.
  const Board denoised = smooth_board(board, PlanOptions{}.smoothing_px);
  fmt::print("{:<10} {:>4} {:<26} {:>10} {:>10} {:>10} {:>8} {:>8}\n", "scene", "N", "method", "error", "vs-denoised",
             "board-err", "ratio", "plan s");
  for (int n : ns) {
    double grid_error = 0;
    for (const auto& method : methods) {
      PlanOptions po;
      po.count = n * n;
      po.method = method == "grid" ? PlanMethod::Grid : method == "greedy" ? PlanMethod::Greedy : PlanMethod::Adaptive;
      auto t0 = std::chrono::steady_clock::now();
      PlanResult plan = plan_positions(board, po);
      double plan_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<Vec2> pos;
      std::vector<double> E;
      std::string measured = "probes";
      if (data) {
        if (method == "grid" && n == 7 && fs::exists(fs::path(a.scene) / "manifest.json")) {
          E = probe_up_irradiance(load_manifest(fs::path(a.scene) / "manifest.json"), &pos);
        } else {
          measured = "board values";
          Board sm = smooth_board(board, po.smoothing_px);
          pos = plan.positions;
          for (const auto& p : pos) E.push_back(sm.sample(p));
        }
      } else {
        render::SimulateOptions po2 = so;
        po2.out_dir = out / fmt::format("{}_{}", method, n * n);
        po2.positions.clear();
        for (size_t i = 0; i < plan.positions.size(); ++i)
          po2.positions.push_back(ProbeEntry{fmt::format("p{:03d}", i), Vec3(plan.positions[i].x, plan.positions[i].y, 0),
                                             {}, {}, Mat3::identity()});
        po2.seed = 11 + n;
        // The grid never changes: a previous run's grid capture in the same folder is reused.
        fs::path man = po2.out_dir / "manifest.json";
        if (!(method == "grid" && fs::exists(man) && load_manifest(man).probes.size() == plan.positions.size()))
          man = render::simulate_capture(scene, po2).manifest;
        E = probe_up_irradiance(load_manifest(man), &pos);
      }
      double err = stage_irradiance_error(board, pos, E);
      double err_dn = stage_irradiance_error(denoised, pos, E);
      if (method == "grid") grid_error = err;
      double ratio = grid_error > 0 ? err / grid_error : 0;
      fmt::print("{:<10} {:>4} {:<26} {:>10.4f} {:>10.4f} {:>10.4f} {:>8.3f} {:>8.1f}{}\n",
                 fs::path(a.scene).filename().string(), n * n, plan.method, err, err_dn, plan.board_error, ratio, plan_s,
                 measured == "probes" ? "" : "  (scored with board values)");
      std::fflush(stdout);
      report["results"].push_back({{"n", n * n}, {"method", plan.method}, {"error", err}, {"error_vs_denoised_board", err_dn}, {"board_error", plan.board_error},
                                   {"ratio_to_grid", ratio}, {"plan_seconds", plan_s}, {"scored_with", measured}});
      if (!a.scene.empty()) {
        write_png(out / fmt::format("plan_{}_{}.png", method, n * n), plan_preview(board, plan.positions), 0.0);
      }
    }
  }
  write_text_atomically(out / "bench_plan.json", report.dump(1) + "\n");
  return 0;
}

Registrar register_bench_plan("bench-plan", "benchmark capture plans against the grid on simulated probes (stage-irradiance error)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<BenchArgs>();
                sub.add_option("scene", a->scene, "builtin:NAME (simulate --list) or a data folder")
                    ->required();
                sub.add_option("-o,--output", a->out, "output folder (simulated captures, plans, bench_plan.json)")->required();
                sub.add_option("--n", a->ns, "grid sides n (N = n^2 positions), comma-separated (default 7,9)");
                sub.add_option("--methods", a->methods, "comma-separated: grid, greedy, adaptive");
                sub.add_option("--size", a->size, "probe size (default 128x64)");
                sub.add_option("--spp", a->spp, "probe samples per pixel (default 32)");
                sub.add_option("--board-spp", a->board_spp, "white-board samples per pixel (default 64)");
                sub.add_option("--board-size", a->board_size, "white-board pixels across (default 256)");
                return [a] { return run_bench(*a); };
              });

}  // namespace
}  // namespace pf::cli
