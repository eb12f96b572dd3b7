#pragma once
// Synthetic bracketed exposures of a known HDR image through a known camera response: the ground truth
// for testing and benchmarking response recovery and merging (and for simulating a camera capture).
#include <cstdint>
#include <functional>
#include <vector>

#include "capture/response.h"
#include "core/image.h"

namespace pf {

struct SyntheticCamera {
  // Normalised response: exposure X = scale * E * dt (clipped to [0, 1]) -> normalised code in [0, 1].
  std::function<double(double)> response;
  double scale = 1;        // radiance-to-exposure gain
  int bits = 8;
  double noise = 0.5;      // Gaussian read noise, in codes (before quantisation)
  uint64_t seed = 1;
};

// The default test camera: a film-like curve with a shoulder, y = 1.6 u / (u + 0.6) with u = X^0.45.
double film_response(double x);

// `count` exposure times spaced geometrically over [shortest, longest].
std::vector<double> geometric_exposures(double shortest, double longest, int count);

// Codes of `radiance` under each exposure (per-pixel noise streams: deterministic in seed).
BracketImages synthesize_brackets(const Image& radiance, const std::vector<double>& exposures,
                                  const SyntheticCamera& camera);

// The true response of the camera as a ResponseCurve (g = ln f^-1 at every code; codes whose inverse
// is not finite are extrapolated from their neighbour).
ResponseCurve true_response(const SyntheticCamera& camera);

}  // namespace pf
