#pragma once
// Synthetic captures: equirect light probes of a "real" scene rendered with the path tracer, laid out
// like the Blender data sets (../shared/data/two_lights): DIR/manifest.json + probes/, held-out probes
// (heldout.json + heldout/), the white-board irradiance image and truth.json.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "io/manifest.h"
#include "render/scene.h"

namespace pf::render {

struct SimulateOptions {
  std::filesystem::path out_dir;
  // Layout: a grid of nx x ny probes over the stage (ids p + iy*nx + ix, x fastest from (x0, y0)),
  // or, when `positions` is not empty, those probes (ids, positions and orientations as given).
  int grid_nx = 7, grid_ny = 7;
  std::vector<ProbeEntry> positions;
  double x0 = -250, x1 = 250, y0 = -250, y1 = 250;  // the stage, in the scene's units
  double height = 0;                                // z of the probe plane
  std::string units = "mm";
  int width = 256, height_px = 128;                 // probe resolution (equirect)
  int heldout = 0;                                  // held-out probes at random stage positions
  bool whiteboard = false;
  int whiteboard_size = 256;                        // pixels across x0..x1
  int spp = 16, whiteboard_spp = 64;
  int max_depth = 4;
  bool direct_only = false;                         // max_depth 0: light that arrives unscattered
  uint64_t seed = 1;
  // Every probe (training and held-out) draws the same per-pixel random streams, as a renderer run
  // with one fixed seed per image does (Blender Cycles' default): render noise then repeats across
  // probes in pixel space, which favours fields that copy probe pixels. Off: independent noise.
  bool shared_noise = false;
  std::string notes;
  // What truth.json says about the room when the scene knows it (built-in scenes): the table's
  // height (NaN: not written) and a description.
  double floor_z = std::numeric_limits<double>::quiet_NaN();
  std::string room;
  nlohmann::json truth_extra = nlohmann::json::object();  // merged into truth.json (e.g. "relight")
};

struct SimulateResult {
  std::filesystem::path manifest, heldout, whiteboard, truth;
  int probes = 0, heldout_probes = 0;
  double seconds = 0;
};

// Grid positions of the layout above (for callers that need them without rendering).
std::vector<ProbeEntry> grid_positions(const SimulateOptions& opts);
// Held-out positions: uniform over the stage, each at least a quarter grid spacing from every
// training probe (deterministic in the seed).
std::vector<ProbeEntry> heldout_positions(const SimulateOptions& opts, const std::vector<ProbeEntry>& train);

SimulateResult simulate_capture(const Scene& scene, const SimulateOptions& opts);

}  // namespace pf::render
