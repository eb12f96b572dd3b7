#include "eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/progress.h"
#include "io/image_io.h"

namespace pf {

namespace {

double median_luminance_ratio(const std::vector<Image>& truth, const std::vector<Image>& pred) {
  std::vector<double> r;
  for (size_t k = 0; k < truth.size(); ++k)
    for (size_t i = 0; i < truth[k].size(); ++i) {
      const double t = luminance(truth[k].pixels[i]), p = luminance(pred[k].pixels[i]);
      if (t > 0 && p > 0 && std::isfinite(t / p)) r.push_back(t / p);
    }
  if (r.empty()) return 1;
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return r[r.size() / 2];
}

}  // namespace

EvalSummary evaluate_field(const IlluminationField& field, const Manifest& heldout, const PredictOptions& opts,
                           bool fit_scale) {
  std::vector<Image> truths, preds;
  std::vector<SphereMap> maps;
  Progress progress("eval " + field.name(), static_cast<int64_t>(heldout.probes.size()), opts.progress);
  for (const auto& e : heldout.probes) {
    if (e.image.empty()) throw Error(heldout.path.string() + ": probe " + e.id + ": no image to compare with");
    truths.push_back(read_image(e.image));
    maps.emplace_back(heldout.projection, truths.back().width, truths.back().height);
    preds.push_back(predict_probe(field, e.position, maps.back(), e.world_from_camera, opts));
    progress.advance();
  }
  progress.done();
  const double scale = fit_scale ? median_luminance_ratio(truths, preds) : 1.0;
  std::vector<ProbeErrors> errs;
  for (size_t k = 0; k < heldout.probes.size(); ++k) {
    if (fit_scale)
      for (auto& p : preds[k].pixels) p = p * static_cast<float>(scale);
    ProbeErrors pe = probe_errors(preds[k], truths[k], maps[k], heldout.probes[k].world_from_camera);
    pe.id = heldout.probes[k].id;
    errs.push_back(std::move(pe));
  }
  EvalSummary s = summarise(std::move(errs));
  if (fit_scale) s.scale = scale;
  return s;
}

}  // namespace pf
