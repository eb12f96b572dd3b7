#pragma once
// Camera response recovery (Debevec & Malik 1997, "Recovering high dynamic range radiance maps from
// photographs"). A code z of channel c was produced by exposure X = E * dt through an unknown monotone
// response; g_c(z) = ln f_c^-1(z) = ln E + ln dt. Given the codes of the same pixels under several
// known exposure times, the least-squares problem
//   sum_ij w(z_ij) [g(z_ij) - ln E_i - ln dt_j]^2 + lambda sum_z w(z) g''(z)^2,  g(z_mid) = 0
// gives g up to the fixed scale. OpenCV's CalibrateDebevec solves the same problem for 8-bit codes only
// (and from 70 samples of one image set); ours also takes 16-bit codes by putting g on K knots over the
// code range (piecewise-linear between knots, so the 65536 codes share K unknowns) and samples across
// every probe of a capture at once.
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

namespace pf {

// One bracketed exposure set of one probe: interleaved RGB codes per exposure, same size for all.
struct BracketImages {
  int width = 0, height = 0;
  int bits = 8;                               // 8 or 16
  std::vector<double> exposures;              // seconds, one per image
  std::vector<std::vector<uint16_t>> codes;   // [exposure][pixel * 3 + channel]
  std::vector<std::filesystem::path> files;   // for messages
};

// Debevec-Malik hat weight on the code range: zero at black (0) and at saturation (max code), so
// clipped codes never vote. Shared by the solver and the merge.
inline double hat_weight(int code, int max_code) {
  const double half = 0.5 * max_code;
  return code <= half ? code : max_code - code;
}

// Sensor noise in *linear codes* (f^-1 scaled so that green's top code maps to the top code), the
// model of Granados et al. 2010 and Hasinoff et al. 2010: a value L has variance
//   L / gain + read_noise^2 + (dL/dz)^2 (1/12 + code_noise^2) + (relative L)^2
// (shot noise, read noise, the code's quantisation and noise added after the response, in codes,
// both through the response's slope: JPEG's quantiser and 4:2:0 chroma, a camera's processing; and a
// floor proportional to the signal for what none explains: response error). gain 0: no model.
struct NoiseModel {
  double gain = 0;        // electrons per linear code
  double read_noise = 0;  // linear codes
  double relative = 0;    // fraction of the signal
  double code_noise = 0;  // codes (version 3; 0 in older files)
  std::string source;     // "estimated", "given", "estimated+given"
  bool empty() const { return !(gain > 0); }
};

struct ResponseCurve {
  // 1: files from before issue 13 (no version key, no noise model); 2: noise model without code_noise
  static constexpr int kVersion = 3;
  int bits = 8;
  std::vector<double> knots;               // code values of the knots, ascending, knots.front()=0
  std::array<std::vector<double>, 3> log;  // g_c at each knot: ln(E dt) in the curve's scale
  double smoothness = 0;                   // lambda it was solved with (informative)
  std::string solver;                      // "debevec-malik", "debevec-malik+robertson", "opencv", "truth"
  NoiseModel noise;                        // empty for version-1 files and OpenCV's solver
  std::vector<int> observations;           // per code (8-bit) or knot: samples behind it (0: extrapolated)

  int max_code() const { return (1 << bits) - 1; }
  bool empty() const { return knots.empty(); }
  // g_c(z), linear interpolation between knots.
  double log_exposure(int channel, double code) const;
  // f_c^-1(z) = exp(g_c(z)) for every code 0..max_code (the merge's lookup table).
  std::vector<float> linear_table(int channel) const;
  // exp(log_exposure(channel, z)) for every code z = 0..max_code(), the same values, found by one walk
  // along the knots instead of a search per code: a 16-bit curve has 65 536 codes, and the merge
  // builds these tables for every probe (its noise model).
  std::vector<double> exposure_table(int channel) const;
  // The factor from f^-1 to linear codes (green's top code -> max_code).
  double linear_code_scale() const;

  nlohmann::json to_json() const;
  static ResponseCurve from_json(const nlohmann::json& j, const std::string& where);
};

void save_response(const ResponseCurve& curve, const std::filesystem::path& path);
ResponseCurve load_response(const std::filesystem::path& path);
// The text of a response file; `where` names it in errors.
ResponseCurve parse_response(const std::string& text, const std::string& where);

struct ResponseOptions {
  double smoothness = 50;   // lambda; scaled by the number of samples per knot internally
  int samples = 2000;       // pixel locations drawn over all probes
  int knots = 256;          // unknowns of g for 16-bit codes (8-bit always uses the 256 codes)
  uint64_t seed = 1;
  // Robertson et al. 2003 refinement of the Debevec-Malik solution: iterations, and the pixel
  // locations it averages over (cheap: no linear system). 0 iterations: Debevec-Malik alone.
  int robertson_iterations = 6;
  int robertson_samples = 20000;
  // Robertson's step from the median code per exposure (E t) instead of the mean E t per code, and
  // the channels tied at a quadratic fit of the top 24 codes (response.cpp: inverse_step, top_fit).
  // Off by default: on two_lights' JPEG brackets 2.15% / 6.21% -> 1.94% / 6.03% (camera seed 2:
  // 2.04% / 6.15% -> 1.87% / 5.89%), but PNG 1.23% / 3.02% -> 1.25% / 3.05% and the calibration
  // captures pooled 1.73% / 6.26% -> 1.74% / 6.26% (docs/benchmarks.md, "The JPEG gap, decomposed").
  // The noise in JPEG's codes is large against the response's slope; the mean E t per code then
  // leans towards where most observations lie, the median code per E t does not.
  bool inverse_regression = false;
  // After Robertson's iterations, the toe (the codes where read noise is a large part of the
  // exposure) from the median code per exposure, and a power law below the darkest sample
  // (response.cpp: anchor_toe); 8-bit. On the toe/shoulder camera codes 1-25: 1.14 -> 0.11 ln RMS.
  bool anchor_toe = true;
  double gain = 0;          // > 0: electrons per linear code instead of the estimate
  double read_noise = -1;   // >= 0: read noise in linear codes instead of the estimate
};

// A reduced set holding `count` pixel locations of `set` (a 1-row image, deterministic in seed),
// skipping strong edges of the middle exposure, where a sub-pixel misalignment of the brackets breaks
// the one-radiance-per-location assumption. Lets a capture's response be solved from all probes
// without holding every probe's brackets in memory.
BracketImages response_candidates(const BracketImages& set, int count, uint64_t seed);

// Samples pixel locations over all sets (stratified by the code of the middle exposure so that dark
// and bright codes are both represented) and solves the Debevec-Malik system per channel with a sparse
// least-squares solve (Eigen SimplicialLDLT on the normal equations). That solution is right in the
// mid-tones but only the smoothness prior holds its ends, where a real response bends (toe, shoulder),
// so it starts Robertson's iteration: merge each sample with the noise-aware weights, then set every
// code's f^-1 to the mean exposure E t of the observations that produced it (the data, not the prior,
// decides the ends; codes with few observations keep the smooth curve's shape), made monotone. The
// channels are tied at saturation (every channel's top code is the same exposure: the sensor clips,
// not the tone curve) and the noise model is fitted last (capture/noise_model.h). Throws pf::Error
// when the sets have fewer than two distinct exposures or mixed bit depths.
ResponseCurve recover_response(std::span<const BracketImages> sets, const ResponseOptions& opts = {});

// OpenCV's cv::CalibrateDebevec on the same data (8-bit only; the probes are stacked into one image
// per exposure, which needs every set to share the exposure times). For comparison; throws otherwise.
ResponseCurve recover_response_opencv(std::span<const BracketImages> sets, const ResponseOptions& opts = {});

// Compares two curves on the code range [lo, hi] after removing each channel's constant offset
// (g is defined up to scale): RMS of the difference of ln f^-1, in natural-log units.
double response_log_rms(const ResponseCurve& a, const ResponseCurve& b, int lo, int hi);

}  // namespace pf
