#pragma once
// Direct rays (paper eq. 1 restricted to R_direct) and their aggregation into blobs: every direct
// pixel is a ray (probe position, direction, radiance, solid angle); the 8-connected direct regions
// of each probe image (wrapping across the equirect seam) are blobs. Clustering works on blobs, not
// pixels, so that millions of direct rays cost O(blobs) in the clustering stage.
#include <cstdint>
#include <vector>

#include "capture/capture.h"
#include "segment/split.h"

namespace pf {

struct DirectRay {
  int probe = 0;
  int pixel = 0;       // row-major index in the probe image
  Vec3 dir;            // world direction, towards the light
  Rgb L;
  float solid_angle = 0;
};

struct DirectBlob {
  int probe = 0;
  int seed_pixel = 0;        // smallest pixel index of the blob (reproduces it by flood fill)
  size_t first = 0, count = 0;  // range in DirectRays::rays
  Vec2 slope;                // luminance x solid angle weighted mean of (w.e1, w.e2) / (w.n)
  double slope_radius = 0;   // RMS distance of its pixels' slopes from the mean
  double pixel_slope = 0;    // slope-space size of one pixel at the blob's direction
  Rgb power;                 // sum L x solid angle
  double min_cos = 1;        // smallest w.n over its pixels
};

struct DirectRays {
  std::vector<DirectRay> rays;   // grouped by blob, blobs in (probe, seed pixel) order
  std::vector<DirectBlob> blobs;
};

// Blobs holding near-horizon pixels (small w.n) are returned too: the builder decides (min_cos).
DirectRays extract_direct_rays(const Capture& capture, const SplitResult& split);

// The 8-connected components of one probe's mask (equirect: columns wrap, and the first and last
// rows also touch their pixels half a turn away, across the pole). labels[k] = component index or
// -1; components ordered by their smallest pixel index.
int label_components(const std::vector<uint8_t>& mask, int width, int height, bool wrap_columns,
                     std::vector<int>* labels);

}  // namespace pf
