#pragma once
// The noise of one exposure's estimate of a pixel's exposure X = f^-1(z), and its estimation from the
// brackets themselves (capture/response.h: NoiseModel). The merge weights each exposure's radiance
// estimate X / t by the inverse of its variance, t^2 / Var(X) (Granados et al. 2010, "Optimal HDR
// reconstruction with linear digital cameras"; Hasinoff et al. 2010, "Noise-optimal capture for high
// dynamic range photography"): a short exposure's value is far noisier than a long one's once divided
// by its time.
#include <array>
#include <span>
#include <vector>

#include "capture/response.h"

namespace pf {

// Per channel and code: X = f^-1(z) in the curve's units and Var(X) from the model (infinite for the
// black and the saturated code, which never vote).
struct CodeNoise {
  std::array<std::vector<double>, 3> x, var;
};
CodeNoise code_noise(const ResponseCurve& curve, const NoiseModel& model);

struct NoiseOverrides {
  double gain = 0;         // > 0: electrons per linear code, not estimated
  double read_noise = -1;  // >= 0: linear codes, not estimated
  size_t max_values = 400000;  // pixel values visited (a stride over the sets)
};

// Fits the model to the brackets: for every pixel and pair of consecutive exposures (t_j < t_k) whose
// codes are both well inside the range, d = L_k - (t_k / t_j) L_j has zero mean and variance
// V(L_k) + (t_k/t_j)^2 V(L_j), linear in 1/gain, read_noise^2, relative^2 and code_noise^2. Bins of equal count over
// the signal give robust variances (median of d^2 / 0.455, immune to the few misaligned pixels); a
// non-negative least-squares fit over the bins gives the parameters. Overrides fix their parameter.
// `fitted` (if given) is false when the sets held too few usable pairs (the model then has only the
// overrides, or no shot noise).
NoiseModel estimate_noise(std::span<const BracketImages> sets, const ResponseCurve& curve,
                          const NoiseOverrides& overrides = {}, bool* fitted = nullptr);

// One probe's own noise model: the fit on its brackets alone (100 000 values), or the curve's model
// where they hold too few usable pairs. A capture's probes may differ in noise (JPEG and PNG files,
// the JPEG quantiser's error on textured scenes: measured on the calibration captures, the merge's
// p90 9.97% against 10.74% with one model per capture; docs/capture.md); the merge weights each
// probe by its own model.
NoiseModel probe_noise(const BracketImages& set, const ResponseCurve& curve, const NoiseOverrides& overrides = {});

}  // namespace pf
