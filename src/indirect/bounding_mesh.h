#pragma once
// The luminous bounding geometry of paper 3.2: a closed triangle mesh around the capture volume.
// Built star-shaped around the capture centre c: the directions from c to the stereo points are
// triangulated on the sphere (Delaunay = convex hull of the unit directions) and every vertex is put
// back at its depth, so each triangle is the flat triangle between three scene points. Because every
// ray from c crosses it exactly once, the mesh is closed and cannot intersect itself, and the
// direction from c is a seamless texture parameterisation. Directions with no point nearby (untextured
// floor or ceiling) get filler vertices on a robustly fitted box; too few points or too little
// coverage of the sphere give a fitted box or sphere instead, reported as a fallback. A box face that
// holds filler vertices (no texture, no stereo points) is placed by a plane sweep: it moves to the
// offset whose surface points the probes see with the most consistent radiance only when that offset
// is clearly (paired test over the same directions) more consistent than the box's own estimate.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "capture/capture.h"
#include "core/pixel_mask.h"
#include "core/vec.h"

namespace pf {

struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside
};

enum class MeshKind : uint8_t { Reconstructed = 0, FallbackBox = 1, FallbackSphere = 2 };
const char* mesh_kind_name(MeshKind k);

struct MeshOptions {
  int min_points = 40;          // fewer stereo points: fallback
  double min_coverage = 0.35;   // fraction of the sphere of directions within gap_deg of a point
  double gap_deg = 10;          // filler vertices where no point is this close
  double outlier_ratio = 0.15;  // depth off the neighbours' median by more than this: outlier
  int smooth_iterations = 1;    // pulls each vertex towards its neighbours' plane (keeps planes flat)
  double smooth_lambda = 0.5;
  double smooth_planarity = 0.02;  // only where the neighbours fit a plane within this (relative rms)
  int fallback_directions = 1500;  // vertices of a fallback box / sphere
  // Plane sweep of box faces with filler vertices (bounding_mesh.cpp): offsets log-uniformly spaced
  // by this relative step (0: no sweep) from the capture volume to sweep_far x the farthest box
  // face; a face moves only when the best offset beats the box's by sweep_min_z standard errors
  // (cross-validated over two halves of the face's directions: no selection bias).
  // Views at more than acos(sweep_min_cos) (78 degrees) from the face's normal do not vote.
  double sweep_step = 0.025;
  double sweep_far = 1.6;
  double sweep_min_z = 3;
  double sweep_min_cos = 0.2;
  double fallback_radius = 0;   // sphere radius without any point; 0: max(2.5 m, 4x the footprint radius)
  bool progress = false;        // an "indirect: mesh" bar (core/progress): outlier passes, swept faces, smoothing
};

struct BoundingMesh {
  TriMesh mesh;
  Vec3 centre;
  Vec3 axis_u{1, 0, 0}, axis_v{0, 1, 0}, axis_n{0, 0, 1};  // the capture plane frame (box axes)
  MeshKind kind = MeshKind::FallbackSphere;
  size_t points_in = 0, points_used = 0, outliers = 0, filler = 0, swept_faces = 0;
  double coverage = 0;
  std::string report;  // one line: what was built and why
};

// masks: per probe, true = direct (for the photo-consistency sweep of untextured faces).
BoundingMesh build_bounding_mesh(const std::vector<Vec3>& points, const Capture& cap,
                                 const PixelMasks& masks, const MeshOptions& opts);

// Evenly spread unit directions (spherical Fibonacci lattice), deterministic.
std::vector<Vec3> fibonacci_directions(int n);
// Distance from c along d (unit) to the inside of an axis-aligned box in the frame (u, v, n) with
// c-relative extents lo/hi; c must be inside.
// face (optional): 2 * axis + (1 for the hi side).
double ray_box_depth(const Vec3& d, const Vec3& u, const Vec3& v, const Vec3& n, const Vec3& lo, const Vec3& hi,
                     int* face = nullptr);

}  // namespace pf
