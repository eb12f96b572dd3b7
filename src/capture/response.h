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

struct ResponseCurve {
  int bits = 8;
  std::vector<double> knots;               // code values of the knots, ascending, knots.front()=0
  std::array<std::vector<double>, 3> log;  // g_c at each knot: ln(E dt) in the curve's scale
  double smoothness = 0;                   // lambda it was solved with (informative)
  std::string solver;                      // "debevec-malik" or "opencv"

  int max_code() const { return (1 << bits) - 1; }
  bool empty() const { return knots.empty(); }
  // g_c(z), linear interpolation between knots.
  double log_exposure(int channel, double code) const;
  // f_c^-1(z) = exp(g_c(z)) for every code 0..max_code (the merge's lookup table).
  std::vector<float> linear_table(int channel) const;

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
};

// A reduced set holding `count` pixel locations of `set` (a 1-row image, deterministic in seed),
// skipping strong edges of the middle exposure, where a sub-pixel misalignment of the brackets breaks
// the one-radiance-per-location assumption. Lets a capture's response be solved from all probes
// without holding every probe's brackets in memory.
BracketImages response_candidates(const BracketImages& set, int count, uint64_t seed);

// Samples pixel locations over all sets (stratified by the code of the middle exposure so that dark
// and bright codes are both represented) and solves the Debevec-Malik system per channel with a sparse
// least-squares solve (Eigen SimplicialLDLT on the normal equations). Throws pf::Error when the sets
// have fewer than two distinct exposures or mixed bit depths.
ResponseCurve recover_response(std::span<const BracketImages> sets, const ResponseOptions& opts = {});

// OpenCV's cv::CalibrateDebevec on the same data (8-bit only; the probes are stacked into one image
// per exposure, which needs every set to share the exposure times). For comparison; throws otherwise.
ResponseCurve recover_response_opencv(std::span<const BracketImages> sets, const ResponseOptions& opts = {});

// Compares two curves on the code range [lo, hi] after removing each channel's constant offset
// (g is defined up to scale): RMS of the difference of ln f^-1, in natural-log units.
double response_log_rms(const ResponseCurve& a, const ResponseCurve& b, int lo, int hi);

}  // namespace pf
