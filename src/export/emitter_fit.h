#pragma once
// The direct part of a field as a handful of emitters a renderer without probefield's field can use
// (a Blender rig, a glTF preview): each cluster becomes its extent polygon on its plane, emitting one
// uniform radiance toward the probes' side, the one that gives at the probe positions the cluster's
// measured power (mean over probes of sum L x solid angle of its direct pixels): L = power / G with
// G the mean over probes of the solid angle under which each sees the polygon's front. What this
// loses (the field's variation over the polygon and with direction, and the probes' blocked views,
// which average in as a dimmer light) is measured by the Blender tests against `probefield render`.
#include <string>
#include <vector>

#include "core/vec.h"
#include "direct/direct_light.h"

namespace pf {

struct RigEmitter {
  std::string name;           // light_00, light_01, ... by power, as `lights` lists them
  std::vector<Vec3> polygon;  // world coordinates, ordered so its right-hand normal is `normal`
  Vec3 normal;                // the side it emits on (toward the probes)
  Rgb radiance;               // uniform radiance over the polygon
  bool oriented = false;      // an extended emitter with a fitted plane (not parallel to the capture plane)
  double area = 0;            // polygon area (capture units^2)
  int cluster = -1;           // index in the field's clusters
};

Vec3 newell_normal(const std::vector<Vec3>& poly);  // twice the area, along the right-hand normal

// What the area `area` at p emitting along `emit` adds to sum L dA cos / r^2 seen from the capture
// plane point x (plane coordinates xy): 0 behind it, times the occluder layer's transmittance.
double seen_weight(const CapturePlane& plane, const OccluderLayer* layer, Vec2 xy, const Vec3& x, const Vec3& p,
                   double area, const Vec3& emit);

// samples: points per polygon (stratified over its fan triangles by area).
std::vector<RigEmitter> fit_emitters(const DirectLight& direct, int samples = 256);

// The polygon a cluster emits from: its extent, or (files of version 1, no extent) a square of its
// hull area centred on its position in its plane.
std::vector<Vec3> emitter_polygon(const DirectCluster& c);

}  // namespace pf
