#pragma once
// The sample-ray structure of one cluster (paper 3.1.2, figure 2 and 3).
//
// Representative points: the paper's greedy procedure over the cluster's ray intersections on its
// optimal plane, (1) start a point at an unassigned intersection (brightest first, deterministic),
// (2) add the nearest unassigned intersection if it lies within `radius` of the point, (3) move the
// point to the mean of its intersections (eq. 3); repeat (2)-(3), then (1) until all are assigned.
// The radius is `radius_pixels` times the median footprint of one probe pixel on the plane.
// Deviation: the means sit inside the intersections' hull, which would shrink the triangulated
// support (and the light's power) by about a radius on every side, so the convex-hull vertices of
// the intersections are added as points too, and so is the hull grown by half a pixel footprint
// (the outermost rays are pixel centres; the pixels reach half a pixel further).
//
// Directional samples: for each point p and each probe j, the radiance of the probe-j pixel that
// looks at p, if that pixel belongs to this cluster, else 0 (blocked or unlit views stay in, so real
// shadows survive interpolation).
//
// Decimation (figure 3): an interior point is dropped when resampling `decimation_tests` random rays
// inside its surrounding polygon (its Delaunay 1-ring) toward every probe with and without it
// differs by less than `decimation_tolerance` times the cluster's brightest mean sample luminance.
// Passes drop an independent set of points (no two neighbours) and repeat until nothing changes.
#include <cstdint>
#include <vector>

#include "direct/clustering.h"
#include "direct/direct_light.h"

namespace pf {

struct StructureOptions {
  double radius_pixels = 0.5;
  double support_growth_pixels = 0.5;  // the hull grown by this many pixel footprints
  double decimation_tolerance = 0.02;
  int decimation_tests = 24;
  int max_decimation_passes = 12;
  uint64_t seed = 1;
};

// Per probe, the direct pixels and the cluster each belongs to (sorted by pixel).
struct PixelLabels {
  std::vector<std::vector<std::pair<int, int>>> per_probe;  // (pixel, cluster), ascending
  // The radiance of each of those pixels (its ray's): the direct part reads no probe after its rays
  // are extracted, so probes in a scratch file need not be mapped again for it.
  std::vector<std::vector<Rgb>> radiance;
  int cluster_of(int probe, int pixel) const;
  // The radiance of a labelled pixel (one that cluster_of finds).
  Rgb radiance_at(int probe, int pixel) const;
};

PixelLabels label_pixels(const Capture& capture, const DirectRays& rays, const std::vector<RayCluster>& clusters);

struct StructureStats {
  size_t points_before_decimation = 0;
  size_t points_after = 0;
};

DirectCluster build_cluster_structure(const Capture& capture, const DirectRays& rays, const RayCluster& cluster,
                                      int cluster_index, const PixelLabels& labels, const StructureOptions& options,
                                      StructureStats* stats);

// The greedy representative points (exposed for tests).
std::vector<Vec2> representative_points(const std::vector<Vec2>& intersections, const std::vector<double>& brightness,
                                        double radius);

// Removes points per the decimation test; samples are points x probes (row = point).
void decimate(std::vector<Vec2>* points, std::vector<Rgb>* samples, size_t probes, const StructureOptions& options);

}  // namespace pf
