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
};

// Fits the model to the brackets: for every pixel and pair of consecutive exposures (t_j < t_k) whose
// codes are both well inside the range, d = L_k - (t_k / t_j) L_j has zero mean and variance
// V(L_k) + (t_k/t_j)^2 V(L_j), linear in 1/gain, read_noise^2 and relative^2. Bins of equal count over
// the signal give robust variances (median of d^2 / 0.455, immune to the few misaligned pixels); a
// non-negative least-squares fit over the bins gives the parameters. Overrides fix their parameter.
NoiseModel estimate_noise(std::span<const BracketImages> sets, const ResponseCurve& curve,
                          const NoiseOverrides& overrides = {});

}  // namespace pf
