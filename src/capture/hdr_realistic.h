#pragma once
// Issue 13's measurement: HDR panoramas turned into brackets like real ones (capture/bracket_synth.h's
// toe/shoulder camera, 8 exposures 1/256..1 s, 8-bit, some probes as JPEG q95 4:2:0 with the exposure
// only in EXIF, the others as PNG), written to files and decoded as `merge` decodes them, then merged
// every way the issue's table compares, scored with the issue's metric (capture/hdr_error.h). The
// HdrRealistic tests run it small; `probefield_bench --benchmark_filter=HdrIssueTable` runs it at the
// issue's size (four probes at 512x256).
#include <filesystem>
#include <string>
#include <vector>

#include "capture/bracket_synth.h"
#include "capture/hdr_error.h"
#include "capture/hdr_merge.h"
#include "capture/response.h"
#include "core/image.h"

namespace pf {

struct RealisticSet {
  std::vector<Image> truth;         // exposure units per second (X = 1 saturates)
  std::vector<BracketImages> sets;  // as decoded from the files
  std::vector<int> jpeg;            // indices of the probes stored as JPEG
  SyntheticCamera cam;
  std::vector<double> exposures;
};

// Brackets of every radiance image through `cam` (its scale is set so that the median luminance of
// all images sits at 18% of saturation in the middle of the bracket, sqrt(t_min t_max), one camera
// setting for the capture; per-image noise seeds 500 + k + 1000 (cam.seed - 1)). `meter_each`: each
// image's own median at that level instead (a photographer metering each scene; independent
// panoramas come in unrelated units). Images whose index is in `jpeg` are written as JPEG with EXIF
// exposures, the others as PNG, into `dir`.
RealisticSet make_realistic_set(const std::vector<Image>& radiance, const std::vector<int>& jpeg,
                                const std::filesystem::path& dir, SyntheticCamera cam = toe_shoulder_camera(),
                                int exposures = 8, bool meter_each = false);

// Real HDR panoramas for the calibration: the eight world HDRIs (Poly Haven, CC0, 1024x512 float
// EXR: city, courtyard, forest, interior, night, studio, sunrise, sunset) that Debian's blender-data
// package installs as Blender's studio lights (scripts/install-deps.sh --with-blender, as CI runs).
// The folder is $PROBEFIELD_PANORAMAS if set, else /usr/share/blender/datafiles/studiolights/world.
// Empty when it or any of the eight is missing.
std::filesystem::path studio_light_dir();
// One of them, box-filtered down to `width` (a power-of-two fraction of 1024), negative values
// (the EXRs' lossy compression leaves a few) clamped to 0.
Image studio_light_panorama(const std::string& name, int width);

// The calibration captures: four captures of four panoramas each, the first two PNG and the last two
// JPEG as in the issue, every panorama once as PNG and once as JPEG.
struct CalibrationCapture {
  std::vector<std::string> panoramas;
  std::vector<int> jpeg;
};
std::vector<CalibrationCapture> calibration_captures();

// Twice the resolution, bilinear, columns wrapping (an equirect panorama).
Image upsample2(const Image& a);

// Every probe of `s` merged with `curve` as `merge` merges it: with noise-aware weights, each probe
// by its own noise model (probe_noise); with `w` otherwise.
std::vector<Image> merge_set(const RealisticSet& s, const ResponseCurve& curve, MergeWeighting w);

struct HdrTableRow {
  std::string name;
  HdrError error;
  double seconds = 0;  // wall time of the row's recovery and merge
};

// The issue's table on `s`: OpenCV CalibrateDebevec + MergeDebevec (OpenCV's defaults: 70 samples,
// lambda 10), the merge before issue 13 (Debevec-Malik, each channel's middle code at 0, hat
// weights), the camera's true response with hat and with hat x exposure-time weights, the true
// response with noise-aware weights (each probe's noise fitted), and `merge` today. `ours` receives today's curve.
// `pools` (if given, resized to the rows) receives every row's per-value errors, to pool captures.
std::vector<HdrTableRow> hdr_issue_table(const RealisticSet& s, ResponseCurve* ours = nullptr,
                                         std::vector<ErrorPool>* pools = nullptr);

// The issue's figures for the rows it has (independent real brackets; median, p90), in the order of
// hdr_issue_table; 0 where the issue gives none.
struct IssueFigure {
  double median, p90;
};
std::vector<IssueFigure> hdr_issue_figures();

}  // namespace pf
