#pragma once
// Feature points on the indirect part of a probe (paper 3.2: Harris and DoG operators). Detection
// runs on six perspective views per probe (cube-map faces widened so a point near a face edge keeps
// its neighbourhood; each point is kept only by the face that owns its direction, so no duplicates),
// where the equirectangular stretching does not distort corners and blobs. Every keypoint is returned
// as a world direction with a SIFT descriptor; Harris corners get upright SIFT descriptors too.
#include <cstdint>
#include <vector>

#include "capture/capture.h"
#include "core/pixel_mask.h"
#include "core/vec.h"

namespace pf {

inline constexpr int kDescriptorSize = 128;

enum class FeatureKind : uint8_t { Harris = 0, Dog = 1 };

struct ProbeFeatures {
  std::vector<Vec3> dirs;             // world unit directions from the probe centre
  std::vector<FeatureKind> kinds;
  std::vector<float> descriptors;     // dirs.size() x kDescriptorSize, L2-normalised rows
  size_t size() const { return dirs.size(); }
  const float* descriptor(size_t i) const { return descriptors.data() + i * kDescriptorSize; }
};

struct FeatureOptions {
  int face_size = 0;             // pixels across the owned +-1 tangent range; 0: from the probe width
                                 // (default_face_size in features.cpp; docs/indirect.md)
  double face_margin = 0.25;     // extra tangent range rendered around each face
  int max_harris_per_face = 400;
  int max_dog_per_face = 400;
  double harris_quality = 0.02;  // relative to the strongest corner of the face
  double denoise_sigma_px = 1.0; // Gaussian pre-blur of each face (face pixels)
  int mask_margin_px = 3;        // keypoints this close (face pixels) to a direct pixel are dropped
  // DoG only, by measurement (issue [10], docs/indirect.md "Detector"): Harris corners with upright
  // SIFT descriptors of their fixed size were 70% of the stage's CPU time (a 129-pixel window each at
  // 512 wide) and held-out indirect error is no worse without them.
  bool harris = false, dog = true;
};

// Global log-luminance tone curve shared by all probes of a capture (so one surface point gets one
// grey level in every probe): [lo, hi] in log luminance map to [0, 255].
struct ToneCurve {
  double log_lo = 0, log_hi = 1;
};
ToneCurve fit_tone_curve(const Capture& cap, const PixelMasks& masks);

// mask: per probe pixel, true = direct light (excluded); empty = no direct pixels.
ProbeFeatures detect_features(const Probe& probe, const SphereMap& map, const PixelMask& mask,
                              const ToneCurve& tone, const FeatureOptions& opts);

// Stand-in direct masks for captures without the energy-histogram split: pixels whose luminance
// exceeds `factor` times the probe's median luminance, dilated by `dilate` pixels.
PixelMasks threshold_masks(const Capture& cap, double factor = 50.0, int dilate = 0);
// Grows each mask by r pixels (equirect columns wrap), so half-covered pixels at a light's rim count
// as direct too.
PixelMask dilate_mask(const PixelMask& mask, int width, int height, int r, bool wrap);

}  // namespace pf
