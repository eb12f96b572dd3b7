#pragma once
// HDR radiance on the bounding mesh by spherical projection from the probes (paper 3.2). The texture
// is parameterised by the direction from the mesh centre (the mesh is star-shaped around it, so this
// is one seamless equirect image). Each texel's surface point is looked up in the nearest probes
// (32 by default) that see it unoccluded and not through a direct pixel; the samples that agree with
// their median (within a factor) are averaged, weighted by how squarely the probe views the surface. Texels no probe sees
// (behind the lights, where every probe reads the light) are filled from their surroundings (OpenCV
// inpainting), so the light is not counted twice: L = L_direct + L_indirect.
#include <cstdint>
#include <vector>

#include "capture/capture.h"
#include "core/image.h"
#include "core/pixel_mask.h"
#include "indirect/bounding_mesh.h"
#include "indirect/mesh_tracer.h"

namespace pf {

struct TextureOptions {
  int width = 0, height = 0;   // 0: the probes' size
  double agreement = 2.0;      // samples outside [median / a, median * a] (luminance) are dropped
  int inpaint_radius = 3;
  // Each texel reads at most this many probes, the nearest to its surface point that see it (0: every
  // probe). Every probe tried costs the texel an occlusion ray; nearer views also have less parallax
  // from the mesh's error (docs/indirect.md, "4. HDR texture": held-out indirect error on 81-probe
  // rooms 2-6% lower than with every probe).
  int max_probes = 32;
  bool progress = false;       // a bar over the texture rows (core/progress)
};

struct TextureStats {
  size_t texels = 0, filled = 0;  // filled: no probe saw them
  double mean_samples = 0;
};

// masks: per probe, true = direct (already dilated as wanted); empty vectors mean no direct pixel.
Image project_texture(const Capture& cap, const PixelMasks& masks, const TriMesh& mesh,
                      const MeshTracer& tracer, const Vec3& centre, const TextureOptions& opts,
                      TextureStats* stats = nullptr);

// Shared-exponent RGB (EXT_texture_shared_exponent's RGB9E5): 4 bytes a texel, relative precision
// 1/512 of the largest channel, range up to 65408.
uint32_t encode_rgb9e5(const Rgb& c);
Rgb decode_rgb9e5(uint32_t v);

}  // namespace pf
