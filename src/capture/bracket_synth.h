#pragma once
// Synthetic bracketed exposures of a known HDR image through a known camera response: the ground truth
// for testing and benchmarking response recovery and merging (and for simulating a camera capture).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "capture/response.h"
#include "core/image.h"

namespace pf {

struct SyntheticCamera {
  // Normalised response: exposure X = scale * E * dt (clipped to [0, 1]) -> normalised code in [0, 1].
  std::function<double(double)> response;
  double scale = 1;        // radiance-to-exposure gain
  int bits = 8;
  double noise = 0.5;      // Gaussian noise added to the code, in 8-bit codes (before quantisation)
  uint64_t seed = 1;
  // Optional per-channel response (channel, X) -> code in [0, 1]; overrides `response` when set.
  std::function<double(int, double)> channel_response = {};
  // Sensor noise before the response: X = 1 collects `full_well` electrons (shot noise, variance =
  // electrons) plus `read_electrons` of Gaussian read noise. 0 disables each.
  double full_well = 0;
  double read_electrons = 0;

  double respond(int channel, double x) const { return channel_response ? channel_response(channel, x) : response(x); }
};

// The default test camera: a film-like curve with a shoulder, y = 1.6 u / (u + 0.6) with u = X^0.45.
double film_response(double x);

// A camera like the ones real light-probe brackets come from: per channel a toe (X^2 / (X + toe)), a
// gamma and a soft shoulder ((1 + s) u / (u + s)), all slightly different per channel, every channel
// mapping X = 1 to the top code; shot noise of a `full_well`-electron sensor and read noise.
SyntheticCamera toe_shoulder_camera(double full_well = 5000, double read_electrons = 8, uint64_t seed = 1);

// `count` exposure times spaced geometrically over [shortest, longest].
std::vector<double> geometric_exposures(double shortest, double longest, int count);

// Codes of `radiance` under each exposure (per-pixel noise streams: deterministic in seed).
BracketImages synthesize_brackets(const Image& radiance, const std::vector<double>& exposures,
                                  const SyntheticCamera& camera);

// The true response of the camera as a ResponseCurve (g = ln f^-1 at every code; codes whose inverse
// is not finite are extrapolated from their neighbour). All channels share one offset (green's middle
// code at 0), so the channels stay tied as the camera ties them.
ResponseCurve true_response(const SyntheticCamera& camera);

// Writes exposure j of `set` as an 8/16-bit PNG, TIFF or JPEG (by extension). JPEGs are quality
// `jpeg_quality` with 4:2:0 chroma subsampling, as cameras write them; `exif_exposure` > 0 stores EXIF
// ExposureTime (JPEG, TIFF). Throws pf::Error naming the file on failure.
void write_bracket(const std::filesystem::path& path, const BracketImages& set, size_t j, double exif_exposure = 0,
                   int jpeg_quality = 95);

}  // namespace pf
