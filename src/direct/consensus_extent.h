#pragma once
// A cluster's extent on its plane (its position is the extent's area centroid): the convex hull of
// the region that at least half of the cluster's probes see lit, not the hull of all its rays.
//
// Why not the hull of every intersection: a hull is an extreme statistic. One blob in which two
// lights touch in a probe's view (it joins one cluster whole, clustering.h) stretches the hull over
// the other light; oblique views of a sphere draw longer footprints on one side; a noisy rim pixel
// of any of 50-80 probes moves a hull vertex. The area centroid of such a hull moved 51 mm on a
// light at 600 mm (DirectSynthetic.LightsAtDifferentHeightsAreFoundAndPlaced) and by up to 1.3%
// between render seeds. The region most probes agree on is a median: one probe's outlier
// footprint, or a light clipped in a few views, does not move it.
//
// Each probe's footprint is the convex hull of its blob's ray intersections grown by half a pixel
// footprint (the outermost rays are pixel centres; a light one pixel wide still covers its pixel).
// The footprints are counted on a raster over the region where `need` of them can overlap; the
// extent is the convex hull of the cells covered by at least `need` = ceil(n / 2) footprints (the
// union when n <= 2), falling back to fewer when the footprints do not overlap that much.
#include <vector>

#include "core/vec.h"

namespace pf {

struct Footprint {
  std::vector<Vec2> polygon;  // convex, counter-clockwise (plane coordinates)
};

// The footprint of one blob: the hull of its intersections `q` grown by `grow` (a square of that
// half-size around their mean when they are fewer than three or collinear).
Footprint grown_footprint(const std::vector<Vec2>& q, double grow);

struct ConsensusExtent {
  std::vector<Vec2> hull;  // counter-clockwise
  Vec2 centroid;
  double area = 0;
  int need = 0;            // footprints covering every cell of the region
};

// `cells` cells along the longer side of the overlap region.
ConsensusExtent consensus_extent(const std::vector<Footprint>& footprints, int cells = 192);

// Area centroid of a simple polygon (the vertex mean when it has no area).
Vec2 polygon_centroid(const std::vector<Vec2>& polygon, double* area);

}  // namespace pf
