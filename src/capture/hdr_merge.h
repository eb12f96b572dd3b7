#pragma once
// HDR assembly of bracketed LDR exposures (Debevec & Malik 1997) for bracketed capture manifests:
//   {"id":"p000","position":[..],"brackets":[{"image":"p000_0.png","exposure":0.0039}, ...]}
// Exposure times come from the manifest, else from the file's EXIF ExposureTime (OpenImageIO).
// Codes are 8- or 16-bit (PNG, JPEG, TIFF). One camera response is recovered per capture from samples
// of all its probes (capture/response.h), or reused from a saved response file.
//
// Per pixel and per channel, E = sum_j w_j(z_j) f^-1(z_j) / dt_j / sum_j w_j(z_j), by default with the
// noise-aware weight w_j(z) = dt_j^2 / Var(f^-1(z)) of the probe's own noise model (the inverse variance
// of exposure j's estimate, fitted on the probe's brackets, the response's model as fallback;
// capture/noise_model.h), zero at black and at saturation (OpenCV's
// MergeDebevec gives codes 0 and 255 a weight of 1 and averages the three channels' weights, so a
// clipped light source pulls its neighbouring exposures down and a clipped channel leaks into the
// others). The Debevec-Malik hat weights stay available for comparison. A channel clipped in every exposure has no valid
// vote: it is clamped to the largest value the brackets can represent (f^-1 of the highest weighted
// code over the shortest exposure) and counted; black in every exposure gives 0. Never NaN.
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "capture/response.h"
#include "core/image.h"
#include "core/probe_spill.h"
#include "io/manifest.h"

namespace pf {

// Reads one probe's brackets: codes, exposure times (manifest, else EXIF), same size and bit depth.
// Errors are one line naming the manifest, the probe and the file.
BracketImages load_brackets(const ProbeEntry& probe, const std::string& manifest_file);

struct MergeStats {
  size_t pixels = 0;
  size_t saturated = 0;  // pixels with a channel clipped in every exposure (clamped)
  size_t black = 0;      // pixels with a channel black in every exposure (set to 0)
  // Power (luminance x solid angle, equirect) the clamped pixels hold after the merge: the light they
  // belong to has at least this much, and `total_power` is the whole probe's, clamped pixels included.
  double saturated_power = 0, total_power = 0;
};

enum class MergeWeighting {
  noise,         // dt^2 / Var(f^-1(z)) from the curve's noise model (hat x dt when it has none)
  hat,           // Debevec-Malik: w(z)
  hat_exposure,  // w(z) dt: a common shot-noise heuristic
};

// Lookup tables for one response: weights and f^-1 per channel and code.
class HdrMerger {
 public:
  explicit HdrMerger(const ResponseCurve& curve, MergeWeighting weighting = MergeWeighting::noise);
  // Merges one set (parallel over rows; each pixel depends only on its own codes: deterministic).
  Image merge(const BracketImages& set, MergeStats* stats = nullptr) const;
  // Rows [r0, r1) into out (already sized), on the calling thread (benchmarks, custom scheduling).
  void merge_rows(const BracketImages& set, int r0, int r1, Image& out, MergeStats* stats) const;
  const ResponseCurve& curve() const { return curve_; }

 private:
  // A vote of exposure dt for code z of channel c adds value_[c][z] * value_scale(dt) to the
  // numerator and weight_[c][z] * weight_scale(dt) to the denominator.
  float value_scale(double dt) const;
  float weight_scale(double dt) const;

  ResponseCurve curve_;
  MergeWeighting weighting_;
  int max_code_ = 255;
  std::vector<float> linear_[3];    // f^-1 per channel and code
  std::vector<float> weight_[3];    // per channel and code, before the exposure's factor
  std::vector<float> value_[3];     // weight_ x f^-1: one load per vote in the merge loop
  // 16-bit: f^-1 of the three channels end to end and, for noise weights, the weight per 16 codes
  // (hdr_merge.cpp, kWeightShift16); hat weights are computed from the code.
  std::vector<float> lin_all_, wq_all_;
};

// OpenCV's cv::MergeDebevec on 8-bit brackets with the given response (for comparison only).
Image merge_opencv_debevec(const BracketImages& set, const ResponseCurve& curve);

struct MergeOptions {
  std::filesystem::path response_file;  // reuse this response instead of recovering one
  ResponseOptions response;             // incl. the --gain / --read-noise overrides
  MergeWeighting weighting = MergeWeighting::noise;
  bool opencv_solver = false;  // recover with cv::CalibrateDebevec instead of ours (8-bit only)
  std::shared_ptr<ProbeSpill> spill;  // where the merged probes go (core/probe_spill.h); null: memory
};

struct MergeReport {
  ResponseCurve curve;
  bool recovered = false;  // false when read from MergeOptions::response_file
  std::vector<MergeStats> stats;  // per probe (empty stats for probes that gave an HDR image)
  std::vector<NoiseModel> noise;  // per probe: the model its noise-aware weights used (else empty)
};

// Loads a manifest whose probes give brackets (or HDR images, or a mix) and returns the HDR capture;
// its manifest's extra["merged_response"] holds the response's JSON (a built field's META keeps it).
// Two passes over the files (samples for the response, then the merge) so that memory stays at one
// probe's brackets per thread whatever the capture size. Saturated pixels are logged per probe.
Capture merge_bracketed_capture(const Manifest& manifest, const MergeOptions& opts, MergeReport* report = nullptr);

}  // namespace pf
