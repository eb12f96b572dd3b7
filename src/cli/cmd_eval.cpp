// probefield eval SOURCE --field F --heldout HELD.json [--whiteboard BOARD.exr --stage X0,X1,Y0,Y1] [--json]
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <optional>

#include "cli/command.h"
#include "core/error.h"
#include "eval/evaluate.h"
#include "eval/stage_irradiance.h"
#include "io/image_io.h"
#include "field/field_factory.h"

namespace pf::cli {
namespace {

struct EvalArgs {
  std::string source, field, probe_id, heldout, whiteboard, stage, board_map;
  int spp = 0;
  bool json = false;
  bool fit_scale = false;
  double albedo = 0.8;
  StageIrradianceOptions board;
};

// The board read and checked before the field opens (a bad board fails fast, naming the file).
std::optional<Board> read_board(const EvalArgs& a) {
  if (a.whiteboard.empty() != a.stage.empty())
    throw Error("eval: --whiteboard and --stage go together (the board's extent on the capture plane)");
  if (a.whiteboard.empty()) return std::nullopt;
  const Stage stage = parse_stage(a.stage, "--stage");
  if (!(a.albedo > 0 && a.albedo <= 1)) throw Error("--board-albedo: expected a value in (0, 1]");
  return board_from_image(read_image(a.whiteboard), stage, a.albedo);
}

nlohmann::json stage_json(const StageIrradiance& si, const EvalArgs& a) {
  return {{"error", si.error},       {"noise", si.noise}, {"mean_field", si.mean_field}, {"mean_board", si.mean_board},
          {"pixels", {si.width, si.height}}, {"spp", si.spp}, {"board", a.whiteboard}, {"albedo", a.albedo}};
}

// The field's prediction in the board's own units (irradiance x albedo / pi, grey), at the size it
// was scored at, so that it can be set beside the board (or diffed with it) in any image tool.
void write_board_map(const StageIrradiance& si, const EvalArgs& a) {
  Image img(si.width, si.height);
  for (size_t i = 0; i < si.field.size(); ++i) {
    const float v = static_cast<float>(si.field[i] * a.albedo / kPi);
    img.pixels[i] = Rgb(v, v, v);
  }
  write_exr(a.board_map, img);
}

int run_eval(const EvalArgs& a) {
  if (a.heldout.empty() && a.whiteboard.empty()) throw Error("eval: nothing to score (give --heldout and/or --whiteboard)");
  if (!a.board_map.empty() && a.whiteboard.empty()) throw Error("eval: --board-map needs --whiteboard");
  std::optional<Manifest> held;
  if (!a.heldout.empty()) held = load_manifest(a.heldout, ManifestKind::Capture);
  std::optional<Board> board = read_board(a);
  FieldRequest req{a.field.empty() ? default_field_for(a.source) : a.field, a.probe_id};
  req.probe_images = false;  // the field reads the .pfield alone
  OpenedField of = open_field(a.source, req);
  nlohmann::json doc = nlohmann::json::object();
  if (held) {
    PredictOptions opts;
    opts.spp = a.spp;
    opts.progress = !a.json;
    EvalSummary s = evaluate_field(*of.field, *held, opts, a.fit_scale);
    if (a.json) doc = nlohmann::json::parse(eval_json(s));
    else fmt::print("{}", eval_table(s, req.field));
    if (!a.json && s.scale) fmt::print("scale       {:.6g} (median truth / prediction luminance, applied)\n", *s.scale);
  }
  if (board) {
    StageIrradianceOptions bo = a.board;
    bo.progress = !a.json;
    StageIrradiance si = stage_irradiance(*of.field, of.capture->plane, *board, bo);
    if (!a.board_map.empty()) write_board_map(si, a);
    if (a.json) doc["stage_irradiance"] = stage_json(si, a);
    else
      fmt::print("stage irradiance {:.4f} (of which sampling noise about {:.4f}; field {}, {}x{} board pixels, {} directions "
                 "each; mean field {:.4g}, board {:.4g})\n",
                 si.error, si.noise, req.field, si.width, si.height, si.spp, si.mean_field, si.mean_board);
  }
  if (a.json) fmt::print("{}\n", doc.dump(1));
  return 0;
}

Registrar register_eval("eval", "score a field's predictions of held-out probes (total, direct, indirect, irradiance)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<EvalArgs>();
                sub.add_option("source", a->source, "capture manifest (.json) or field (.pfield)")->required();
                sub.add_option("--field", a->field, "single | nearest | uniform | nonuniform")
                    ->check(CLI::IsMember({"single", "nearest", "uniform", "nonuniform"}));
                sub.add_option("--probe", a->probe_id, "probe id for --field single");
                sub.add_option("--heldout", a->heldout, "held-out probes (manifest JSON with images)");
                sub.add_option("--whiteboard", a->whiteboard,
                               "white-board image on the capture plane: adds stage_irradiance (needs --stage)");
                sub.add_option("--stage", a->stage, "the board's extent X0,X1,Y0,Y1 (capture units, as plan and simulate)");
                sub.add_option("--board-albedo", a->albedo, "the board's albedo (default 0.8, as plan)");
                sub.add_option("--board-spp", a->board.spp, "directions per board pixel (default 256)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--board-size", a->board.max_size, "board pixels across at most (default 128)")
                    ->check(CLI::PositiveNumber);
                sub.add_option("--board-map", a->board_map,
                               "write the field's prediction of the board (EXR, the board's units, at --board-size)");
                sub.add_option("--spp", a->spp, "samples per pixel of the predictions (default: the field's)")
                    ->check(CLI::PositiveNumber);
                sub.add_flag("--fit-scale", a->fit_scale,
                             "multiply the predictions by the median truth/prediction luminance ratio first "
                             "(fields from merged brackets know radiance up to one scale)");
                sub.add_flag("--json", a->json, "print the JSON document instead of a table");
                return [a] { return run_eval(*a); };
              });

}  // namespace
}  // namespace pf::cli
