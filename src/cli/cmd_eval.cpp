// probefield eval SOURCE --field F --heldout HELD.json [--json]
#include <fmt/format.h>

#include "cli/command.h"
#include "core/error.h"
#include "eval/evaluate.h"
#include "field/field_factory.h"

namespace pf::cli {
namespace {

struct EvalArgs {
  std::string source, field, probe_id, heldout;
  int spp = 0;
  bool json = false;
  bool fit_scale = false;
};

int run_eval(const EvalArgs& a) {
  Manifest held = load_manifest(a.heldout, ManifestKind::Capture);
  FieldRequest req{a.field.empty() ? default_field_for(a.source) : a.field, a.probe_id};
  OpenedField of = open_field(a.source, req);
  PredictOptions opts;
  opts.spp = a.spp;
  opts.progress = !a.json;
  EvalSummary s = evaluate_field(*of.field, held, opts, a.fit_scale);
  if (a.json) fmt::print("{}\n", eval_json(s));
  else fmt::print("{}", eval_table(s, req.field));
  if (!a.json && s.scale) fmt::print("scale       {:.6g} (median truth / prediction luminance, applied)\n", *s.scale);
  return 0;
}

Registrar register_eval("eval", "score a field's predictions of held-out probes (total, direct, indirect, irradiance)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<EvalArgs>();
                sub.add_option("source", a->source, "capture manifest (.json) or field (.pfield)")->required();
                sub.add_option("--field", a->field, "single | nearest | uniform | nonuniform")
                    ->check(CLI::IsMember({"single", "nearest", "uniform", "nonuniform"}));
                sub.add_option("--probe", a->probe_id, "probe id for --field single");
                sub.add_option("--heldout", a->heldout, "held-out probes (manifest JSON with images)")->required();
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
