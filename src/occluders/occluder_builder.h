#pragma once
// Issue 12: reconstructs, per direct cluster, the occluders between the capture plane and the light
// as an opacity layer (direct/occluder_layer.h), and turns the cluster's samples into unshadowed
// ones so the layer alone casts the shadow (never counted twice).
//
//  1. Background: per world direction of the upper hemisphere, a high quantile over the probes of
//     the luminance they see that way. An occluder near the light is close to the probes, so its
//     silhouette moves across the probes' views by parallax and only a few probes see it in any one
//     direction; the far background (ceiling, walls, the light itself) is seen by most.
//  2. Opacity of a probe pixel: how much darker than the background it is, a ramp from 1/4 darker
//     (render noise, shading of the background) to 3/4 darker (an unlit occluder seen against a lit
//     ceiling or the light).
//  3. Plane sweep: for candidate heights between the capture plane and the cluster's plane, every
//     cell of a grid on that plane gathers the opacity every probe sees through it, from the probes
//     whose view of the cell lies within a cone around the light line through the cell. On the
//     occluders' plane the probes agree; elsewhere the silhouettes of different probes land in
//     different cells. Agreement = sum over cells of mean^2 / sum of mean of squares (1 = all
//     probes agree; scale-free). The best height is refined by a parabola through its neighbours.
//     When the silhouettes are not trusted (the occluders no darker than what is behind them), only
//     the views into the light's support say anything, and one probe's views do not overlap its
//     neighbours' at the occluders' height: the height is then the one whose layer, built from one
//     checkerboard half of the probes, best predicts which of the other half's views are blocked,
//     and the layer is made only when it beats the no-layer prediction clearly (docs/occluders.md).
//  4. The layer at that height, at half a probe pixel's footprint: transmittance = 1 - mean opacity.
//  5. Unshadowing: a sample (point v, probe j) whose view of v crosses the layer where it is not
//     clear is replaced by the inverse-distance mean of the nearest probes' samples of v whose views
//     are clear.
//
// Compact and extended clusters on planes parallel to the capture plane get a layer; oriented ones
// (windows on walls) do not (a layer parallel to the capture plane does not separate the probes
// from a wall). A cluster whose sweep finds no opaque cells gets none.
#include <nlohmann/json.hpp>

#include "capture/capture.h"
#include "direct/direct_light.h"
#include "direct/occluder_layer.h"

namespace pf {

struct OccluderOptions {
  int heights = 48;            // candidate heights of the sweep
  // Probes per cell: those nearest to where the light line through the cell meets the capture
  // plane (the cone around the light line that sees the cell most nearly as the light does).
  int neighbours = 9;
  // The region on the capture plane whose shadows the layer covers: the probes' bounding box scaled
  // about its centre (2: a 500 mm stage gives the 1 m ground square of the relight layout).
  double region_scale = 2.0;
  int max_cells = 512;         // per side of the final grid
  // Also run the cross-validated sweep of cue (a) alone on every swept cluster, whatever its cues,
  // and report it as `cross_validation_any` (the statistic's null distribution on scenes without
  // occluders, docs/occluders.md). Decides nothing: the layers are the same.
  bool cross_validate_every_cluster = false;
  bool progress = true;        // an "occluders" bar (core/progress): background rows, then each cluster's sweep
};

struct OccluderBuildResult {
  OccluderSet occluders;
  DirectLight direct;          // the input with unshadowed samples and the occluders attached
  nlohmann::json report;       // per layer: cluster, height, consensus, cells, opaque cells; the sweep
  double seconds = 0;
};

// threshold: the split's direct luminance (a view at least this bright sees the light).
OccluderBuildResult build_occluders(const Capture& capture, const DirectLight& direct, double threshold,
                                    const OccluderOptions& options = {});

// Step 5 alone (exposed for tests): the direct part's samples with what `occluders` explains
// replaced from unoccluded neighbours, the occluders attached.
DirectLight unshadow_samples(const DirectLight& direct, std::shared_ptr<const OccluderSet> occluders);

}  // namespace pf
