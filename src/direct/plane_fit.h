#pragma once
// The pose of an extended emitter's virtual plane, fitted in 3-D (a generalisation of paper eq. 2).
//
// Stages, in order:
// 1. Centre: the point nearest (least squares, weights = blob power) to the clusters' central rays
//    (each blob's power-weighted mean direction from its probe). Rays of one emitter meet there
//    whatever its orientation.
// 2. Extended or compact: a cluster is *extended* when either
//    (a) the median of its blobs' widths, sqrt(pixel count), is at least `extended_pixels` (14):
//        each probe resolves the emitter's shape well enough for the shape to tell its pose (a
//        300 mm panel at 1.4 m or a 0.8 m window at 1.5 m at 512x256: 17 and ~40 pixels); or
//    (b) at least 3 views vote (footprint_voters: >= min_blob_pixels pixels, footprint within
//        voter_area_ratio of the median) and the plane parallel to the capture plane, on its own
//        best offset, spreads the footprints' shapes at least `tilt_evidence` (4) times as much as
//        the fitted pose (stages 1, 3, 4): the parallel plane does not explain the views. The
//        pixel width does not separate a tilted lamp from a small light overhead (a 220x160 mm
//        lamp at 1.64 m spans 7.7 x 5.6 degrees, a 60 mm square at 450 mm 7.6; 10.9 and ~10 px at
//        512x256), the parallax of its tilt does: measured at 512x256, the wall lamp 10.4x (normal
//        found 59.0 deg from vertical, truth 58.8), outside_lights' 60 mm squares facing down
//        1.29-1.90x, two_lights' 50 mm squares 1.60 and 1.69x (its 5 mm sphere has no voters).
//    Compact clusters keep the paper's plane parallel to the capture plane (clustering.h).
// 3. Normal: the plane through the centre on which the probes' footprints agree. Each probe's
//    pixels of the cluster, intersected with a candidate plane, have an area-weighted covariance
//    C_j; on the emitter's own plane every probe that sees all of it draws the same polygon, so the
//    C_j coincide; on any other plane they differ by each probe's perspective. The objective is
//    sum_j w_j |C_j - mean C|^2 / (sum_j w_j |mean C|^2) (Frobenius; w_j = pixel count). Why not the
//    hull area over pose: a plane facing the stage shrinks every footprint by the cosine of the
//    obliquity, so the minimum-area pose leans toward the stage when the baseline is small against
//    the obliquity; the spread of shapes is scale-free and vanishes only on the emitter's plane.
//    Candidates: every direction within `max_view_angle` of the mean view direction for which all
//    seeing probes are in front of the plane (a one-sided emitter is seen from its front only), a
//    spherical Fibonacci scan of `scan_normals`, then a pattern search (4 degrees down to 0.001). Blobs of fewer than
//    `min_blob_pixels` pixels (an emitter seen nearly edge-on, a clipped sliver) do not vote: their
//    covariance is pixel noise, and the plane hits they would need stay finite either way.
// 4. Offset: the shape spread says little about the plane's offset along its normal, and the
//    meeting point of stage 1 is biased along the view (a flat emitter seen obliquely looks brighter,
//    per solid angle, at its near edge, so the power-weighted central rays aim short or long). The
//    plane is slid along its normal to where the probes' footprints' area centroids coincide: on
//    the emitter's plane every probe that sees all of it has the emitter's own area centroid, on a
//    plane in front of or behind it the centroids spread with each probe's parallax. (Not the
//    paper's hull-area minimum: the hull shrinks with the distance, which leans toward the probes,
//    the 1.4-1.6% low heights of the ceiling panels.) Stage 3 scores every candidate
//    normal on its own stage-4 plane: at a wrong offset the shapes can agree better on a wrong
//    orientation than on the right one (seen on a wall emitter the nearest probes see edge-on).
// No mesh prior is used yet (the bounding mesh is built after the direct part).
#include <cmath>
#include <optional>
#include <vector>

#include "capture/capture.h"
#include "direct/direct_rays.h"

namespace pf {

struct PlanePose {
  Vec3 centre, normal;
};

struct PoseFitOptions {
  double extended_pixels = 14;
  // Stage 2's second route: a cluster below extended_pixels is extended when the parallel plane's
  // footprint spread is at least this many times the fitted pose's (0: off).
  double tilt_evidence = 4;
  int scan_normals = 600;         // over the whole sphere (8 degrees apart); ~40% fall in the 80 degree cone
  double max_view_angle = 80;     // degrees from the mean view direction
  int min_blob_pixels = 16;
  // A view votes on the offset only when its footprint's area is within this factor of the
  // median's (footprint_voters).
  double voter_area_ratio = std::sqrt(2.0);
  size_t rays_per_blob = 400;     // deterministic stride subsample per blob
};

// Stage 1 (nullopt: fewer than two non-parallel rays).
std::optional<Vec3> ray_meeting_point(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs);
// Stage 2's measure: the median blob width in pixels.
double median_blob_width(const DirectRays& rays, const std::vector<int>& blobs);
// Stage 2's second route: footprint_spread of the plane parallel to the capture plane through the
// pose's centre, on its own best offset (stage 4), over that of the fitted pose.
double tilt_evidence(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                     const PlanePose& pose, const PoseFitOptions& options);
// Stage 3's objective for the plane through `centre` with `normal` (pointing away from the probes);
// infinity when a voting probe's rays miss it.
double footprint_spread(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                        const Vec3& centre, const Vec3& normal, const PoseFitOptions& options);
// Stage 4's objective: the power of the spread of the voting probes' footprint area centroids on
// the plane (mean squared distance from their mean); infinity when a probe's rays miss it.
double centroid_spread(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                       const Vec3& centre, const Vec3& normal, const PoseFitOptions& options);
// The blobs that see the whole emitter, for stage 4: at least min_blob_pixels pixels, and a
// footprint (sum of its pixels' areas on the plane through `centre` with `normal`) within
// voter_area_ratio of the median footprint of such blobs. On a plane parallel to the capture plane
// every probe's footprint of a flat emitter facing it is the same shape scaled by one factor (a
// central projection from a point of the capture plane), so the areas compare at any height: a view
// clipped by an occluder or the frame sees less (its centroid is not the emitter's), a blob in which
// two lights touch sees more; either would pull the offset.
std::vector<int> footprint_voters(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                                  const Vec3& centre, const Vec3& normal, const PoseFitOptions& options);
// Stage 4: the centre moved along the normal to the minimum of centroid_spread.
Vec3 fit_plane_offset(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                      const Vec3& centre, const Vec3& normal, const PoseFitOptions& options);
// Stages 1, 3 (with 4 inside), 4 (the caller has decided the cluster is extended): centre and normal.
std::optional<PlanePose> fit_plane_pose(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                                        const PoseFitOptions& options);
// Stage 3: the normal (pointing away from the probes), nullopt when no candidate is valid.
// start: refine from this normal with the pattern search only (no scan).
std::optional<Vec3> fit_plane_normal(const Capture& capture, const DirectRays& rays, const std::vector<int>& blobs,
                                     const Vec3& centre, const PoseFitOptions& options,
                                     std::optional<Vec3> start = std::nullopt);

}  // namespace pf
