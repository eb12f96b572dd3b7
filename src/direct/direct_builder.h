#pragma once
// Builds the direct part of the non-uniform field from a capture: split (segment/split.h), direct
// rays and blobs, clustering on virtual planes with optimal heights, then per cluster the sample-ray
// structure (representative points, directional samples, decimation).
#include <string>
#include <utility>
#include <vector>

#include "core/pixel_mask.h"
#include "direct/clustering.h"
#include "direct/direct_light.h"
#include "direct/ray_structure.h"
#include "segment/split.h"

namespace pf {

struct DirectBuildOptions {
  SplitOptions split;
  ClusterOptions cluster;
  StructureOptions structure;
  // Sub-rays per pixel side of the power-keeping sample projection (direct/sample_projection.h);
  // 0 keeps the paper's point samples.
  int sample_projection = 4;
  bool progress = true;
};

struct StageTime {
  std::string name;
  double seconds = 0;
};

struct DirectBuildResult {
  SplitResult split;                               // threshold, histogram (its masks are released once read)
  DirectLight direct;
  PixelMasks used_masks;                           // direct pixels the direct part holds (per probe)
  std::vector<std::pair<int, int>> dropped_blobs;  // (probe, seed pixel): direct blobs handed back to indirect
  std::vector<StageTime> times;
  int64_t direct_rays = 0, rays_used = 0;
  // What went back to the indirect part: blobs seen by too few probes (no cluster explains them),
  // near a probe's horizon, or of a cluster left with fewer than two probes.
  int64_t dropped_rays = 0;
  Rgb direct_power, dropped_power;                 // sums of L x solid angle
  size_t blobs = 0, points_before_decimation = 0, points = 0;
};

DirectBuildResult build_direct(const Capture& capture, const DirectBuildOptions& options);
// The share of the direct power (luminance) handed back to the indirect part.
double dropped_share(const DirectBuildResult& result);

// The masks of the direct pixels a built field uses, recomputed from its threshold and the blobs it
// handed back (deterministic: the same components as the build).
PixelMasks used_direct_masks(const Capture& capture, double threshold,
                             const std::vector<std::pair<int, int>>& dropped_blobs);

}  // namespace pf
