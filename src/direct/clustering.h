#pragma once
// Virtual planes and clustering of direct rays (paper 3.1.1, eq. 2).
//
// Linkage: single linkage over blobs. The distance of two blobs a, b (of different probes) is read on
// the virtual planes parallel to the capture plane: their central rays cross the plane at height h at
// q_a(h), q_b(h); d(a, b) = min over h > 0 of |q_a(h) - q_b(h)| / s(h), where s(h) is the two blobs'
// footprint on that plane (their slope radii plus one pixel each, times the height above the probes).
// Two rays of one compact light cross at its height (d ~ 0); rays of different lights do not meet.
// Cut: d <= link_cut (1 by default: the rays pass within the blobs' own extent). Distances are
// evaluated between blobs of neighbouring probes (edges of the probes' Delaunay triangulation, all
// pairs below 3 probes): chains of neighbours connect every probe that sees a light, and the cost is
// O(edges x blobs per probe^2) instead of O(rays^2). Clusters are kept in a union-find; the
// clustering does not depend on a height,
// so a cluster is the same set of rays on every virtual plane.
//
// Height: per cluster, the height minimising the convex-hull area of all its rays' intersections
// (CGAL hull): a geometric scan of `height_scan` heights around the median linking height (x/8..x8),
// then golden-section refinement in the best bracket (robust to the hull's piecewise behaviour).
#include <vector>

#include "capture/capture.h"
#include "direct/direct_rays.h"
#include "direct/plane_fit.h"
#include "direct/virtual_plane.h"

namespace pf {

struct ClusterOptions {
  double link_cut = 1.0;
  int min_probes = 2;         // a cluster seen by fewer probes has no defined height
  double min_cos = 0.02;      // blobs with pixels nearer the horizon than this go back to indirect
  int height_scan = 40;
  int golden_iterations = 30;
  size_t hull_max_rays = 20000;  // deterministic stride subsample for the height search
  // Merges must keep the cluster's central rays meeting at one 3-D point within each blob's own
  // extent x link_cut (clustering.cpp, RayMeeting): lights far apart at one height do not chain.
  bool merge_check = true;
  bool orient_extended = true;         // extended emitters get a fitted plane pose (direct/plane_fit.h)
  bool refine_parallel_height = true;  // compact lights: the height where whole views' footprint centroids agree
  PoseFitOptions pose;
};

struct RayCluster {
  std::vector<int> blobs;        // indices into DirectRays::blobs
  double height = 0;             // optimal plane height above the capture plane (along its normal)
  double hull_area = 0;
  VirtualPlane frame;            // parallel to the capture plane at `height`, unless oriented
  bool oriented = false;
  std::vector<Vec2> hull;        // hull polygon of the intersections on the frame (CCW)
  Vec2 centroid;                 // area centroid of that polygon (frame coords): the light's position
  int64_t rays = 0;
  int probes = 0;                // probes that see it
  Rgb power_sum;                 // sum over its rays of L x solid angle
};

struct ClusteringResult {
  std::vector<RayCluster> clusters;  // by power, largest first
  std::vector<int> rejected_blobs;   // blobs handed back to the indirect part
};

// progress: a "direct: clustering" bar (core/progress) over the probe pairs linked and the clusters
// placed (each cluster's height search and pose fit count as much as all the links).
ClusteringResult cluster_direct_rays(const Capture& capture, const DirectRays& rays, const ClusterOptions& options,
                                     bool progress = false);

// The cluster's plane pose and extent: an extended emitter's fitted plane (plane_fit.h) or the
// parallel plane at its height; then its rays' hull polygon on that plane and the polygon's area
// centroid (one definition of a light's position for every light).
void place_cluster(const Capture& capture, const DirectRays& rays, const ClusterOptions& options, RayCluster* cluster);

// The cluster's extent on its frame (hull, centroid, hull_area): the region at least half of its
// probes see lit (direct/consensus_extent.h).
void set_extent(const Capture& capture, const DirectRays& rays, RayCluster* cluster);

// Intersection of a ray from a probe with the plane at `height` (plane coordinates).
Vec2 intersect_at_height(const CapturePlane& plane, const Vec3& origin, const Vec3& dir, double height);
// Convex-hull area of the cluster's ray intersections at a height (stride-subsampled to max_rays).
double cluster_hull_area(const Capture& capture, const DirectRays& rays, const RayCluster& cluster, double height,
                         size_t max_rays);

}  // namespace pf
