#include "export/emitter_variation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/rng.h"
#include "export/blender_rig.h"
#include "io/image_io.h"
#include "testing/testing.h"

namespace pf {
namespace {

// A 100 mm square light 1 m above an n x n probe grid over 400 x 400 mm whose field is separable
// but far from uniform: across the light its radiance goes from 0.2 to 1.8 of the mean (along e1),
// and toward the probes from 0.4 to 1.6 (along the capture plane's e1), each linear, so the field's
// barycentric interpolation reproduces both exactly.
double spatial(Vec2 q) { return 1 + 0.8 * q.x / 50; }
double toward(Vec2 s) { return 1 + 0.6 * s.x / 200; }

struct Shape {
  int probes = 5;                          // per side
  bool blocked_corner = false;             // a real blocker (no occluder layer) over x, y > 50
  double noise = 0;                        // per-probe multiplicative noise (uniform +-)
  bool trend = true;                       // the linear trend toward the probes
};

DirectLight varying_light(const Shape& sh = {}) {
  CapturePlane plane;
  plane.degenerate = false;
  std::vector<Vec2> probes;
  const double step = 400.0 / (sh.probes - 1);
  for (int j = 0; j < sh.probes; ++j)
    for (int i = 0; i < sh.probes; ++i) probes.emplace_back(-200 + step * i, -200 + step * j);
  Rng rng(0, 11);
  std::vector<double> noise;
  for (size_t k = 0; k < probes.size(); ++k) noise.push_back(1 + sh.noise * (2 * rng.uniform() - 1));
  DirectCluster c;
  c.height = 1000;
  c.frame = VirtualPlane::parallel(plane, 1000);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) c.points.emplace_back(-50 + 25 * i, -50 + 25 * j);
  const Rgb colour(1.0f, 0.8f, 0.6f);
  for (const Vec2& q : c.points)
    for (size_t k = 0; k < probes.size(); ++k) {
      const Vec2 s = probes[k];
      const bool blocked = sh.blocked_corner && s.x > 50 && s.y > 50;
      const double dir = (sh.trend ? toward(s) : 1.0) * noise[k];
      c.samples.push_back(blocked ? Rgb(0.0f) : colour * static_cast<float>(spatial(q) * dir));
    }
  for (Vec2 q : {Vec2(-50, -50), Vec2(50, -50), Vec2(50, 50), Vec2(-50, 50)}) c.extent.push_back(c.frame.from_plane(q));
  c.position = c.frame.from_plane({0, 0});
  c.hull_area = 1e4;
  c.power = Rgb(2.0f, 1.6f, 1.2f);
  c.rays = 100;
  c.probes_seeing = static_cast<int>(probes.size());
  return DirectLight(plane, probes, {c});
}

// The field's own irradiance-like measure at x: sum L dA cos / r^2 over a fine grid on the light.
double field_irradiance(const DirectLight& d, const Vec3& x) {
  const DirectCluster& c = d.clusters()[0];
  double sum = 0;
  const int n = 64;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      Vec2 q(-50 + 100 * (i + 0.5) / n, -50 + 100 * (j + 0.5) / n);
      auto hit = d.locate(0, q);
      if (!hit) continue;
      Vec3 dv = c.frame.from_plane(q) - x;
      double r2 = dot(dv, dv);
      sum += luminance(d.cluster_value(0, x, *hit)) * (100.0 / n) * (100.0 / n) * (dv.z / std::sqrt(r2)) / r2;
    }
  return sum;
}

struct Fitted {
  RigEmitter uniform;
  EmitterVariation varying;
};

Fitted fit(const DirectLight& d) {
  std::vector<RigEmitter> e = fit_emitters(d);
  EXPECT_EQ(e.size(), 1u);
  return {e[0], fit_variation(d, e[0].cluster, e[0])};
}

TEST(EmitterVariation, CarriesTheFieldsVariationOverTheLightAndTowardTheStage) {
  DirectLight d = varying_light();
  Fitted f = fit(d);
  const EmitterVariation& v = f.varying;
  ASSERT_GE(v.triangles.size(), 100u);
  // Over the light: the vertex radiance follows the spatial factor (9x from edge to edge).
  double lo = 1e30, hi = 0;
  for (size_t i = 0; i < v.vertices.size(); ++i) {
    const double x = v.vertices[i].x, got = luminance(v.radiance[i]);
    if (std::abs(x + 50) < 1e-6) lo = got;
    if (std::abs(x - 50) < 1e-6) hi = got;
    EXPECT_NEAR(v.radiance[i].g / v.radiance[i].r, 0.8, 1e-3);
  }
  EXPECT_NEAR(hi / lo, spatial({50, 0}) / spatial({-50, 0}), 0.02 * hi / lo);
  // Toward the stage: the rig's irradiance follows the field's at every probe within 0.5%, where the
  // uniform emitter's is flat and misses by up to 40%.
  const CapturePlane& plane = d.plane();
  double ratio0 = 0, worst = 0, worst_uniform = 0, mean_rig = 0;
  for (const Vec2& xy : d.probe_xy()) {
    const Vec3 x = plane.from_plane(xy);
    const double field = field_irradiance(d, x);
    const double rig = luminance(rig_irradiance(v, f.uniform.normal, plane, x));
    EmitterVariation flat;
    flat.vertices = f.uniform.polygon;
    for (size_t k = 1; k + 1 < flat.vertices.size(); ++k) flat.triangles.push_back({0, int(k), int(k + 1)});
    flat.radiance.assign(flat.vertices.size(), f.uniform.radiance);
    const double uni = luminance(rig_irradiance(flat, f.uniform.normal, plane, x));
    if (ratio0 == 0) ratio0 = rig / field;
    worst = std::max(worst, std::abs(rig / field / ratio0 - 1));
    worst_uniform = std::max(worst_uniform, std::abs(uni / field / ratio0 - 1));
    mean_rig += rig / d.probe_xy().size();
  }
  EXPECT_LT(worst, 0.005);
  EXPECT_GT(worst_uniform, 0.3);
  // And its mean over the probes is the cluster's measured power.
  EXPECT_NEAR(mean_rig, luminance(d.clusters()[0].power), 0.01 * luminance(d.clusters()[0].power));
}

TEST(EmitterVariation, BlockedViewsDarkenTheDirectionFactorNotTheLight) {
  Shape sh;
  sh.probes = 9;
  sh.blocked_corner = true;
  DirectLight d = varying_light(sh);
  Fitted f = fit(d);
  const EmitterVariation& v = f.varying;
  // The vertex radiance keeps the spatial shape (blocked views are left out of its mean).
  double lo = 0, hi = 0;
  for (size_t i = 0; i < v.vertices.size(); ++i) {
    if (std::abs(v.vertices[i].x + 50) < 1e-6) lo = luminance(v.radiance[i]);
    if (std::abs(v.vertices[i].x - 50) < 1e-6) hi = luminance(v.radiance[i]);
  }
  EXPECT_NEAR(hi / lo, 9.0, 0.5);
  // The blocked corner of the stage gets (nearly) nothing; the opposite corner its full share.
  EXPECT_LT(v.direction_at({200, 200}), 0.05f);
  EXPECT_GT(v.direction_at({-200, -200}), 0.3f);
  const CapturePlane& plane = d.plane();
  const double dark = luminance(rig_irradiance(v, f.uniform.normal, plane, plane.from_plane({200, 200})));
  const double lit = luminance(rig_irradiance(v, f.uniform.normal, plane, plane.from_plane({-200, 200})));
  EXPECT_LT(dark, 0.05 * lit);
}

// Per-probe noise of +-20% and no trend: D is smoothed flat (the rig does not paint the noise over
// the stage); with the trend, D keeps it.
TEST(EmitterVariation, DirectionFactorKeepsTheTrendNotTheProbesNoise) {
  Shape sh;
  sh.probes = 9;
  sh.noise = 0.2;
  sh.trend = false;
  EmitterVariation flat = fit(varying_light(sh)).varying;
  auto [lo, hi] = std::minmax_element(flat.direction.begin(), flat.direction.end());
  EXPECT_LT(*hi / *lo, 1.1) << "width " << flat.width;
  sh.trend = true;
  EmitterVariation trend = fit(varying_light(sh)).varying;
  const double want = toward({200, 0}) / toward({-200, 0});
  const double got = trend.direction_at({200, 0}) / trend.direction_at({-200, 0});
  EXPECT_NEAR(got, want, 0.1 * want) << "width " << trend.width;
}

// The rig's texture: file row 0 is the image's top, Blender's v = 1, the far side of the capture
// plane's e2; the script maps s to (u, v) with the axes and offsets rig.json gives.
TEST(EmitterVariation, RigTextureRowsAndAxesMatchTheDirectionFactor) {
  Shape sh;
  sh.probes = 9;
  sh.blocked_corner = true;
  DirectLight d = varying_light(sh);
  testing::TempDir dir;
  RigOptions o;
  write_blender_rig(dir.path() / "rig", d, nullptr, o);
  std::ifstream in(dir.path() / "rig" / "rig.json");
  const auto rig = nlohmann::json::parse(in);
  const auto& var = rig["emitters"][0]["variation"];
  const Image img = read_image(dir.path() / "rig" / var["direction"]["texture"].get<std::string>());
  auto texel = [&](Vec2 s) {  // as the script's nodes and Cycles' Linear + EXTEND lookup do
    const Vec3 sb = d.plane().from_plane(s) * o.scale;
    double uv[2];
    for (int k = 0; k < 2; ++k) {
      const auto& ax = var["direction"][k == 0 ? "u" : "v"];
      uv[k] = sb.x * ax["axis"][0].get<double>() + sb.y * ax["axis"][1].get<double>() +
              sb.z * ax["axis"][2].get<double>() + ax["offset"].get<double>();
    }
    const int c = std::clamp(static_cast<int>(uv[0] * img.width), 0, img.width - 1);
    const int r = std::clamp(static_cast<int>((1 - uv[1]) * img.height), 0, img.height - 1);
    return img.at(c, r).r;
  };
  const EmitterVariation v = fit(d).varying;
  for (Vec2 s : {Vec2(-200, -200), Vec2(200, 200), Vec2(-200, 200), Vec2(200, -200)})  // outer cell centres
    EXPECT_NEAR(texel(s), v.direction_at(s), 0.02) << s.x << "," << s.y;
  EXPECT_LT(texel({200, 200}), 0.05f);
}

TEST(EmitterVariation, DirectionFactorIsBilinearBetweenCellCentresAndClampedOutside) {
  EmitterVariation v;
  v.grid = 2;
  v.lo = Vec2(0, 0), v.hi = Vec2(4, 4);  // cell centres at 1 and 3
  v.direction = {1, 2, 3, 4};           // row j = 0: (1, 2); row 1: (3, 4)
  EXPECT_FLOAT_EQ(v.direction_at({1, 1}), 1);
  EXPECT_FLOAT_EQ(v.direction_at({3, 1}), 2);
  EXPECT_FLOAT_EQ(v.direction_at({1, 3}), 3);
  EXPECT_FLOAT_EQ(v.direction_at({2, 2}), 2.5);
  EXPECT_FLOAT_EQ(v.direction_at({-10, -10}), 1);
  EXPECT_FLOAT_EQ(v.direction_at({10, 10}), 4);
}

}  // namespace
}  // namespace pf
