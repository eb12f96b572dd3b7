#pragma once
// `probefield eval`: predict every held-out probe with a field, as `probe` does, and score it.
#include <filesystem>

#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/illumination_field.h"
#include "io/manifest.h"

namespace pf {

// heldout: a positions file whose probes give images (validated like a capture).
// fit_scale: the predictions are first multiplied by one global scale, the median over every pixel of
// every held-out probe of truth / prediction luminance (pixels where both are positive), as a field
// built from merged brackets knows radiance only up to the response's scale (issue 13); the scale
// is reported in EvalSummary::scale.
EvalSummary evaluate_field(const IlluminationField& field, const Manifest& heldout,
                           const PredictOptions& opts = {}, bool fit_scale = false);

}  // namespace pf
