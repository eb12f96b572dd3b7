#include "eval/evaluate.h"

#include "core/error.h"
#include "core/progress.h"
#include "io/image_io.h"

namespace pf {

EvalSummary evaluate_field(const IlluminationField& field, const Manifest& heldout, const PredictOptions& opts) {
  std::vector<ProbeErrors> errs;
  Progress progress("eval " + field.name(), static_cast<int64_t>(heldout.probes.size()), opts.progress);
  for (const auto& e : heldout.probes) {
    if (e.image.empty()) throw Error(heldout.path.string() + ": probe " + e.id + ": no image to compare with");
    Image truth = read_image(e.image);
    SphereMap map(heldout.projection, truth.width, truth.height);
    Image pred = predict_probe(field, e.position, map, e.world_from_camera, opts);
    ProbeErrors pe = probe_errors(pred, truth, map, e.world_from_camera);
    pe.id = e.id;
    errs.push_back(std::move(pe));
    progress.advance();
  }
  progress.done();
  return summarise(std::move(errs));
}

}  // namespace pf
