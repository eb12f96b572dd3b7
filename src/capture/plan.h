#pragma once
// Adaptive capture planning from a photo of a diffuse white board laid on the capture plane (paper,
// section 4.2): more probe positions where the board's irradiance changes (shadow edges), fewer where
// it is flat.
//
// A plan is judged by its stage-irradiance error: each probe's upward irradiance, interpolated
// piecewise-linearly over the Delaunay triangulation of the positions, against the board's
// irradiance at every board pixel, sum |E_interp - E_board| / sum E_board. The planner only has the
// board, so it minimises the same error with the (denoised) board standing in for the probes:
// a greedy insertion from a coarse grid (each step tries the worst-interpolated pixel of several
// triangles and keeps the insertion that lowers the error most), then a pattern search that moves
// every position (corners fixed, edge positions along their edge) while the error drops; the same
// search is also run from the regular grid when N is a square, and the better plan is kept, so a plan
// never does worse than the grid on the board. Gradient-proportional density (Lloyd) was measured to
// lose to the grid (issue 6): shadow interiors get no probe.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/vec.h"

namespace pf {

struct Stage {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
};

// The board's irradiance (luminance) as a scalar grid over the stage: row 0 at y1, column 0 at x0.
struct Board {
  int width = 0, height = 0;
  std::vector<double> E;  // row-major irradiance
  Stage stage;

  double at(int c, int r) const { return E[static_cast<size_t>(r) * width + c]; }
  // Stage position of pixel centre (c, r) and back (continuous pixel coordinates).
  Vec2 to_stage(double u, double v) const {
    return {stage.x0 + u / width * (stage.x1 - stage.x0), stage.y1 - v / height * (stage.y1 - stage.y0)};
  }
  Vec2 to_pixel(const Vec2& p) const {
    return {(p.x - stage.x0) / (stage.x1 - stage.x0) * width, (stage.y1 - p.y) / (stage.y1 - stage.y0) * height};
  }
  // Bilinear irradiance at a stage position (clamped at the border).
  double sample(const Vec2& p) const;
};

// From a board render/photo: value = 0.8/pi x irradiance (Lambertian, albedo 0.8), so E = Y pi / 0.8.
Board board_from_image(const Image& img, const Stage& stage, double albedo = 0.8);
// A Gaussian-blurred copy (sigma in pixels; separable, clamped borders): photo noise suppression.
Board smooth_board(const Board& b, double sigma_px);
// Box-filtered to at most max_size pixels across (the planner's working resolution).
Board downsample_board(const Board& b, int max_size);

// Stage-irradiance error of values at positions (stage coordinates) against the board.
double stage_irradiance_error(const Board& board, std::span<const Vec2> positions, std::span<const double> values);
// The interpolated image (for previews and tests); pixels outside the hull get 0.
std::vector<double> interpolate_over_board(const Board& board, std::span<const Vec2> positions,
                                           std::span<const double> values);

enum class PlanMethod {
  Adaptive,  // greedy insertion + pattern search, best of the greedy and the grid start (default)
  Greedy,    // greedy insertion only (the baseline measured in issue 6)
  Grid,      // the regular n x m grid closest to N positions
};

struct PlanOptions {
  int count = 49;
  PlanMethod method = PlanMethod::Adaptive;
  double smoothing_px = 1.5;  // board denoising before planning (in board pixels)
  int work_size = 128;        // the planner's working resolution (pixels across)
  int candidates = 6;         // triangles tried per greedy insertion
};

struct PlanResult {
  std::vector<Vec2> positions;   // stage coordinates, corners first
  double board_error = 0;        // stage-irradiance error with board values at the positions
  std::string method;            // which start won (adaptive) or the method
};

// Deterministic (no randomness, no thread-count dependence). count >= 4.
PlanResult plan_positions(const Board& board, const PlanOptions& opts);
// The n x m grid (n m = count when count is a square) over the stage, x fastest from (x0, y0).
std::vector<Vec2> grid_plan(const Stage& stage, int count);

// An 8-bit preview: the tone-mapped board with the positions as dots (and `compare` as small rings).
Image plan_preview(const Board& board, std::span<const Vec2> positions, std::span<const Vec2> compare = {},
                   int min_size = 512);

}  // namespace pf
