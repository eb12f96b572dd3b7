#include "direct/sample_projection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "capture/capture.h"
#include "direct/direct_builder.h"

namespace pf {
namespace {

// A sphere light a third of a pixel wide over a dim environment, probes box-filtered over 8x8
// sub-pixel samples like a renderer's pixels: each probe sees the light in one to four pixels.
const Vec3 kLight(30, -20, 500);
constexpr double kRadius = 4;
constexpr int kW = 128, kH = 64, kSS = 8;

Rgb radiance(const Vec3& o, const Vec3& d) {
  Vec3 oc = o - kLight;
  double b = dot(oc, d), c = dot(oc, oc) - kRadius * kRadius;
  if (b < 0 && b * b - c >= 0) return Rgb(20000.0f);
  return Rgb(static_cast<float>(0.2 + 0.1 * d.z));
}

Capture box_filtered_capture() {
  Manifest m;
  std::vector<Image> imgs;
  SphereMap map(Projection::Equirect, kW, kH);
  for (int iy = 0; iy < 5; ++iy)
    for (int ix = 0; ix < 5; ++ix) {
      ProbeEntry e;
      e.id = std::string("p").append(std::to_string(iy * 5 + ix));
      e.position = Vec3(-200 + 100.0 * ix, -200 + 100.0 * iy, 0);
      Image img(kW, kH);
      for (int r = 0; r < kH; ++r)
        for (int c = 0; c < kW; ++c) {
          Rgb sum;
          for (int s = 0; s < kSS * kSS; ++s)
            sum += radiance(e.position, *map.direction(c + (s % kSS + 0.5) / kSS, r + (s / kSS + 0.5) / kSS));
          img.at(c, r) = sum / static_cast<float>(kSS * kSS);
        }
      m.probes.push_back(e);
      imgs.push_back(std::move(img));
    }
  return make_capture(m, std::move(imgs));
}

// Power of the direct part seen at a probe position: sum of L x solid angle within 8 degrees of the
// light (16x16 stratified directions per pixel: the light is a pixel wide).
double power_near_light(const Capture& cap, size_t j, const DirectLight* field) {
  const SphereMap& map = cap.map;
  const Vec3 x = cap.probes[j].position, to = normalize(kLight - x);
  double sum = 0;
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c) {
      if (dot(map.pixel_direction(c, r), to) < std::cos(8 * kPi / 180)) continue;
      double L = 0;
      for (int s = 0; s < 256; ++s) L += luminance(field->Li(x, *map.direction(c + (s % 16 + 0.5) / 16, r + (s / 16 + 0.5) / 16)));
      sum += L / 256 * map.pixel_solid_angle(c, r);
    }
  return sum;
}

// The worst relative power error over the training positions.
double worst_power_error(const Capture& cap, int projection) {
  DirectBuildOptions o;
  o.progress = false;
  o.sample_projection = projection;
  DirectBuildResult b = build_direct(cap, o);
  EXPECT_EQ(b.direct.clusters().size(), 1u);
  double worst = 0;
  for (size_t j = 0; j < cap.probes.size(); ++j) {
    // The truth: the probe's pixels the direct part holds (dim fringe pixels below the split's
    // threshold belong to the indirect part).
    double truth = 0;
    const auto& mask = b.used_masks[j];
    for (size_t k = 0; k < mask.size(); ++k)
      if (mask[k]) truth += luminance(cap.probes[j].image[k]) * cap.map.pixel_solid_angle(int(k % kW), int(k / kW));
    if (truth <= 0) continue;
    worst = std::max(worst, std::abs(power_near_light(cap, j, &b.direct) / truth - 1));
  }
  return worst;
}

TEST(DirectSampleProjection, SubPixelLightKeepsItsPowerAtEveryProbe) {
  Capture cap = box_filtered_capture();
  double projected = worst_power_error(cap, 4), point = worst_power_error(cap, 0);
  EXPECT_LT(projected, 0.06);
  EXPECT_LT(projected, 0.5 * point) << "point samples: " << point;
}

}  // namespace
}  // namespace pf
