#pragma once
// Stereo between probes at known positions (paper 3.2): features of two probes are matched and each
// match becomes a 3-D point at the midpoint of the two rays' closest approach. Repetitive textures
// (checkers) defeat a plain descriptor ratio test, so candidates are first restricted to the spherical
// epipolar constraint (both rays in one half-plane through the baseline, the second ray turned further
// from the baseline than the first), then ratio test and cross-check. Matches are chained into tracks
// over many pairs; a track is a point only when at least `min_views` probes agree on it within the
// angular tolerance (least-squares point closest to all its rays, worst rays dropped one by one).
// Each track is then extended to every probe that has a matching feature where the point projects;
// a point must be confirmed by a fraction of all probes spread in two directions over the plane
// (a periodic texture seen along one baseline direction makes consistent ghosts).
#include <cstddef>
#include <vector>

#include "capture/capture.h"
#include "indirect/features.h"

namespace pf {

struct MatchOptions {
  // Angles are in probe pixels (2 pi / width), so the tolerances follow the probes' resolution.
  double epipolar_tol_px = 1.0;       // distance of a ray from the other's epipolar plane
  double min_epipole_angle_deg = 8;   // rays this close to the baseline carry no depth: skipped
  double min_parallax_px = 2.0;       // near-parallel rays are rejected
  double ratio = 0.8;                 // best / second-best descriptor distance
  double max_descriptor_distance = 0.6;  // RootSIFT L2 (descriptors have unit length)
  int max_partners = 12;              // probe pairs per probe (spread over baselines); all pairs when few
  int min_views = 3;                  // probes that must confirm a track
  double track_tol_px = 1.5;          // every ray of a track passes this close to its point
  double min_confirmation = 0.25;     // fraction of all probes that must see a point (after extension)
  double min_spread = 0.25;           // the confirming probes' spread across / along (sqrt eigenvalues)
};

struct StereoStats {
  size_t features = 0, pairs = 0, pair_matches = 0, tracks = 0, points = 0;
  double median_residual_px = 0;  // over the accepted points' rays
};

struct StereoPoints {
  std::vector<Vec3> points;
  std::vector<int> views;  // probes confirming each point
  StereoStats stats;
};

// The probe pairs that are matched: all when each probe has at most max_partners others, otherwise
// each probe with max_partners others chosen evenly over the distance ranks (short and long
// baselines), deduplicated; ordered (i < j) and sorted, so the result is deterministic.
std::vector<std::pair<int, int>> choose_pairs(const Capture& cap, int max_partners);

// The probes whose features are detected and matched: every probe when there are at most
// max_probes (or max_probes <= 0); otherwise max_probes of them spread over the capture by
// farthest-point sampling from the probe nearest the positions' centroid (ties: the lower index),
// in ascending order, so the choice is deterministic and keeps the capture's longest baselines.
std::vector<int> featured_probes(const Capture& cap, int max_probes);

// Matches of probe a's features into probe b's and back (index into the other probe or -1), before
// the cross-check. Both directions share one frame around the baseline, so each feature's epipolar
// angles are computed once per pair.
struct PairMatches {
  std::vector<int> ab, ba;
};
PairMatches match_pair(const ProbeFeatures& fa, const Vec3& pa, const ProbeFeatures& fb, const Vec3& pb,
                       double pixel_angle, const MatchOptions& opts);

// progress: a bar (core/progress) over the pair matching and over the tracks.
StereoPoints triangulate_features(const Capture& cap, const std::vector<ProbeFeatures>& features,
                                  const MatchOptions& opts, bool progress = false);

}  // namespace pf
