#pragma once
// Issue 12: what blocks a direct cluster between the capture plane and the light, as one
// depth-aware opacity layer per cluster: a plane parallel to the capture plane at the occluders'
// height (found by the parallax of their silhouettes, occluders/occluder_builder.h), holding the
// transmittance of the occluders on a regular 2-D grid in capture-plane coordinates.
//
// Why a layer and not carved voxels or a mesh: the probes see the occluders as dark silhouettes in a
// cone around the light; one plane per cluster turns every probe pixel of that cone into one
// transmittance sample at a known point (a plane sweep), so the depth comes from the agreement of
// many probes and the shadow detail from every probe's pixels, not only from the one pixel that sees
// the light. A point light's shadow below the occluders is exact for a layer at any height (it is
// a central projection from the light), so the height matters only for parallax between probes and
// for the penumbrae of area lights; a volume would cost a third dimension of samples the probes
// (all on one plane, looking up) cannot resolve well. It exports as one textured quad (alpha = 1 - T)
// or as the triangles of its opaque cells.
#include <cstdint>
#include <vector>

#include "capture/capture.h"
#include "core/vec.h"

namespace pf {

class ByteReader;
class ByteWriter;

struct OccluderLayer {
  int cluster = -1;            // index of the direct cluster it shadows
  double height = 0;           // offset along the capture-plane normal (0 < height < the cluster's)
  Vec2 origin;                 // capture-plane coordinates of cell (0, 0)'s lower corner
  double cell = 1;             // cell side (capture units)
  int nx = 0, ny = 0;
  std::vector<uint8_t> transmittance;  // nx * ny, row-major (x fastest), 255 = clear
  double consensus = 0;        // agreement of the probes at the chosen height, in [0, 1] (informative)
  // The shadow's emitter: the cluster's extent scaled about its centroid by this (0 = a point). The
  // extent is the emitter grown by a pixel's footprint (each probe's views are pixel centres), so a
  // light smaller than a pixel would cast penumbrae a footprint wide. Not in OCCL: META's
  // "occluder_emitter_scale" (an older file, or reader, gets 1: today's softer shadows).
  double emitter_scale = 1;

  // Bilinear transmittance at capture-plane point q of the layer; 1 outside the grid.
  float at(Vec2 q) const;
  // Transmittance of the segment from x (height xh above the capture plane, plane coordinates xq)
  // along w (its components wq in the plane, wn along the normal): 1 when the ray does not cross
  // the layer upwards.
  float along(Vec2 xq, double xh, Vec2 wq, double wn) const {
    if (!(wn > 0) || xh >= height) return 1.0f;
    const double t = (height - xh) / wn;
    return at(Vec2(xq.x + wq.x * t, xq.y + wq.y * t));
  }
  // World-space corners of cell (i, j) of the layer (for the mesh export).
  Vec3 corner(const CapturePlane& plane, double i, double j) const {
    return plane.from_plane(Vec2(origin.x + i * cell, origin.y + j * cell), height);
  }
};

// Every layer of a field (clusters without occluders have none).
struct OccluderSet {
  std::vector<OccluderLayer> layers;
  bool empty() const { return layers.empty(); }
  // The layer of cluster c, nullptr when it has none.
  const OccluderLayer* of_cluster(int c) const;
  // Whether p is one of the occluders: within a quarter of some layer's height of that layer, over a
  // cell within two cells of an opaque one (transmittance < 1/2; the slack is for the few mm a
  // stereo point's depth is off by). The indirect part keeps such points out of its bounding mesh
  // (issue 12: leaves must not pull the mesh off the ceiling).
  bool holds(const CapturePlane& plane, const Vec3& p) const;
  void serialize(ByteWriter& w) const;
  // clusters: the direct part's cluster count (a layer naming another cluster is an error).
  static OccluderSet deserialize(ByteReader& r, size_t clusters);
};

}  // namespace pf
