// probefield plan WHITEBOARD.exr --count N --stage X0,X1,Y0,Y1 -o positions.json [--png plan.png]
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "capture/plan.h"
#include "cli/command.h"
#include "core/error.h"
#include "io/image_io.h"
#include "io/manifest.h"

namespace pf::cli {
namespace {
namespace fs = std::filesystem;

struct PlanArgs {
  std::string board, stage, out, png, method = "adaptive", units = "mm", prefix = "p";
  int count = 49;
  double height = 0, smoothing = 1.5;
};

int run_plan(const PlanArgs& a) {
  const Stage stage = parse_stage(a.stage, "--stage");
  if (!units_to_mm(a.units)) throw Error("--units: unknown units \"" + a.units + "\" (expected mm, cm or m)");
  Board board = board_from_image(read_image(a.board), stage);
  PlanOptions po;
  po.count = a.count;
  po.smoothing_px = a.smoothing;
  po.method = a.method == "grid" ? PlanMethod::Grid : a.method == "greedy" ? PlanMethod::Greedy : PlanMethod::Adaptive;
  PlanResult plan = plan_positions(board, po);

  Manifest m;
  m.units = a.units;
  m.mm_per_unit = *units_to_mm(a.units);
  m.extra["plan"] = {{"board", fs::absolute(a.board).string()},
                     {"stage", {stage.x0, stage.x1, stage.y0, stage.y1}},
                     {"method", plan.method},
                     {"board_error", plan.board_error}};
  const int digits = std::max<int>(3, static_cast<int>(std::to_string(plan.positions.size() - 1).size()));
  for (size_t i = 0; i < plan.positions.size(); ++i) {
    ProbeEntry e;
    e.id = fmt::format("{}{:0{}d}", a.prefix, i, digits);
    e.position = Vec3(plan.positions[i].x, plan.positions[i].y, a.height);
    m.probes.push_back(e);
  }
  if (!a.png.empty()) write_png(a.png, plan_preview(board, plan.positions), 0.0);
  save_manifest(m, a.out);
  std::vector<double> gv;
  auto grid = grid_plan(stage, a.count);
  Board smooth = smooth_board(board, a.smoothing);
  for (const auto& p : grid) gv.push_back(smooth.sample(p));
  fmt::print("plan        {} positions ({}) -> {}\n", plan.positions.size(), plan.method, a.out);
  fmt::print("board error {:.4f} (stage-irradiance error with the board's own values; {}-position grid: {:.4f})\n",
             plan.board_error, grid.size(), stage_irradiance_error(smooth, grid, gv));
  if (!a.png.empty()) fmt::print("preview     {}\n", a.png);
  return 0;
}

Registrar register_plan("plan", "plan capture positions from a white-board image: dense along irradiance changes",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<PlanArgs>();
                sub.add_option("board", a->board, "white-board image (EXR; value = 0.8/pi x irradiance)")->required();
                sub.add_option("--count", a->count, "number of positions (>= 4)")->required()->check(CLI::Range(4, 100000));
                sub.add_option("--stage", a->stage, "X0,X1,Y0,Y1: the board's extent (row 0 at Y1, column 0 at X0)")
                    ->required();
                sub.add_option("-o,--output", a->out, "positions file (manifest JSON without images)")->required();
                sub.add_option("--png", a->png, "preview: the plan over the tone-mapped board");
                sub.add_option("--method", a->method, "adaptive | greedy | grid")
                    ->check(CLI::IsMember({"adaptive", "greedy", "grid"}));
                sub.add_option("--height", a->height, "z of the positions (default 0)");
                sub.add_option("--units", a->units, "units of the stage (mm, cm, m)");
                sub.add_option("--smoothing", a->smoothing, "board denoising sigma in pixels (default 1.5)")
                    ->check(CLI::NonNegativeNumber);
                return [a] { return run_plan(*a); };
              });

}  // namespace
}  // namespace pf::cli
