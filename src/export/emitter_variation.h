#pragma once
// What of a cluster's variation a Cycles emitter can carry (issue 11 of the list, #15): the field's
// radiance from a point p of a light toward x is, per vertex of its triangulation, a colour times a
// luminance that depends on where the line from p through x meets the capture plane. The rig keeps
// that structure, separated into two factors Cycles can evaluate:
//   L(p -> x) = R(p) * D(s),   s = where the line from p through x meets the capture plane,
// R a colour per vertex of the subdivided extent polygon (a colour attribute, linear over each
// triangle) and D a grey texture over the stage (an image looked up from the shader's Position and
// Incoming vectors). R is the field's mean radiance at p over the probes that see its front; D is
// the ratio of the field's irradiance to R's at each probe, smoothed over the stage by local linear
// regression with a width chosen by leave-one-probe-out cross-validation, so the rig's irradiance
// follows the field's where the light really varies with direction, not the probes' noise. A last
// scale per channel makes the irradiance at the probe positions equal the cluster's measured power
// (export/emitter_fit.h), as the uniform emitter does.
// What remains lost: variation that does not separate so (a point's own directional pattern
// differing from its neighbours'), and detail finer than the subdivision and the texture's cells.
#include <array>
#include <vector>

#include "direct/direct_light.h"
#include "export/emitter_fit.h"

namespace pf {

struct EmitterVariation {
  std::vector<Vec3> vertices;                 // world, on the emitter's polygon
  std::vector<std::array<int, 3>> triangles;  // right-hand normal = the emitter's normal
  std::vector<Rgb> radiance;                  // R per vertex (already scaled to the measured power)
  // D over the capture plane: grid x grid cells covering [lo, hi] in the capture plane's frame,
  // cell (i, j) centred at lo + (hi - lo) * ((i + 0.5) / grid, (j + 0.5) / grid); row j, column i.
  int grid = 1;
  Vec2 lo, hi;
  std::vector<float> direction;
  double width = 0;  // the kernel width D was smoothed with (capture units; infinite: one plane)
  // D at s (bilinear between cell centres, clamped at the border: an image texture with Linear
  // interpolation and EXTEND extension).
  float direction_at(Vec2 s) const;
};

struct VariationOptions {
  int triangles = 256;  // about this many triangles per emitter
  int grid = 20;        // D's cells per side
};

// ci: the cluster e was fitted from (e.polygon, e.normal).
EmitterVariation fit_variation(const DirectLight& direct, int ci, const RigEmitter& e, const VariationOptions& o = {});

// The rig's radiance toward x, summed as irradiance-like sum L dA cos / r^2 over the emitter (the
// measure the fit matches; for tests), four points per triangle.
Rgb rig_irradiance(const EmitterVariation& v, const Vec3& emit_normal, const CapturePlane& plane, const Vec3& x);

}  // namespace pf
