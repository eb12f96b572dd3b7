#pragma once
// Directional samples that keep every probe's power (a deviation from the paper's point samples).
//
// The paper stores, per representative point and probe, the radiance of the probe pixel that looks
// at the point. For a light one to three pixels wide (a bulb, a small spot) such point samples of a
// pixelated box, interpolated linearly over a triangulation whose points are half a pixel apart,
// lose or gain up to a fifth of the light's power from one probe to the next (measured: mean -4% to
// -19% on the point light of two simulated captures). Here each probe's cluster pixels are splatted
// instead onto the hat functions phi_v of the final Delaunay triangulation (k x k sub-rays per pixel,
// each carrying L x its plane area) and divided by the hats' integrals (a third of the area of the
// triangles around v): the lumped L2 projection. It is non-negative, and the integral over the plane
// of the interpolated samples equals that of the probe's pixels for every probe, so a light's power
// seen from a training position is kept exactly (a sub-ray that falls outside the support goes to
// the nearest point).
#include <vector>

#include "capture/capture.h"
#include "core/vec.h"
#include "direct/ray_structure.h"
#include "direct/virtual_plane.h"

namespace pf {

// samples: points x probes (row = point), overwritten. Pixels of cluster `cluster_index` only.
void project_samples(const Capture& capture, const PixelLabels& labels, int cluster_index, const VirtualPlane& plane,
                     const std::vector<Vec2>& points, std::vector<Rgb>* samples, int subsamples = 4);

}  // namespace pf
