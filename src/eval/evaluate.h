#pragma once
// `probefield eval`: predict every held-out probe with a field, as `probe` does, and score it.
#include <filesystem>

#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/illumination_field.h"
#include "io/manifest.h"

namespace pf {

// heldout: a positions file whose probes give images (validated like a capture).
EvalSummary evaluate_field(const IlluminationField& field, const Manifest& heldout,
                           const PredictOptions& opts = {});

}  // namespace pf
