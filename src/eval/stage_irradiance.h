#pragma once
// `eval --whiteboard BOARD.exr --stage X0,X1,Y0,Y1` (issue 8, #12): the field's cosine-weighted
// irradiance at every board pixel's centre on the capture plane against the board's (value x pi /
// albedo). Unlike `plan`'s metric, which interpolates the probes' irradiance, this asks the field
// itself between the probes, where its shadows must be right.
#include <cstdint>

#include "capture/capture.h"
#include "capture/plan.h"
#include "field/illumination_field.h"

namespace pf {

struct StageIrradianceOptions {
  int spp = 256;         // directions per pixel: half from the field's Sample, half cosine-weighted (MIS)
  int max_size = 128;    // the board box-filtered to at most this many pixels across first
  uint64_t seed = 1;
  bool progress = true;
};

struct StageIrradiance {
  double error = 0;       // sum |E_field - E_board| / sum E_board over the pixels (plan's measure)
  // The estimate's own Monte Carlo noise on the same scale: sum |a - b| / (2 sqrt 2) / sum E_board
  // for two independent halves a, b of each pixel's directions (about the mean absolute deviation
  // of their average from its expectation).
  double noise = 0;
  double mean_field = 0, mean_board = 0;
  int width = 0, height = 0, spp = 0;
  std::vector<double> field;  // E_field per pixel, row-major as the board (for previews and tests)
};

// The board lies on the capture plane (its height at each stage point); E is the luminance of the
// irradiance about the plane's normal.
StageIrradiance stage_irradiance(const IlluminationField& f, const CapturePlane& plane, const Board& board,
                                 const StageIrradianceOptions& o = {});

// The irradiance about n at x, estimated with about n_dirs directions: half from the field's Sample,
// half cosine-weighted, each stratified on a jittered grid, combined by MIS (power heuristic);
// rng_seq: the random stream (one per pixel).
double irradiance_at(const IlluminationField& f, const Vec3& x, const Vec3& n, int n_dirs, uint64_t rng_seq,
                     uint64_t seed);

}  // namespace pf
