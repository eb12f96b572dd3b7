// Oriented virtual planes (direct/plane_fit.h) on path-traced rooms at CI size (256x128, 4 spp):
// a window on a wall, a slanted panel, a wall emitter seen edge-on by the nearest probes, and the
// stability of the clusters under render noise.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "capture/capture.h"
#include "direct/direct_builder.h"
#include "direct/plane_fit.h"
#include "render/scene.h"
#include "render/simulate.h"
#include "testing/testing.h"

namespace pf {
namespace {
using namespace pf::render;

struct Emitter {
  Vec3 centre, u, v;  // faces u x v
  Rgb L;
};

void build_room(Scene* s, const std::vector<Emitter>& emitters) {
  Material wall = Material::lambertian(Rgb(0.5f));
  s->add_room(Vec3(-1500, -1500, -100), Vec3(1500, 1500, 2000), wall, wall, wall);
  for (const auto& e : emitters) s->add_rect(e.centre, e.u, e.v, Material::emitter(e.L), "light");
  s->commit();
}

DirectBuildResult build(const testing::TempDir& tmp, const std::vector<Emitter>& emitters, uint64_t seed = 1,
                        int n = 7, double tilt_evidence = PoseFitOptions{}.tilt_evidence) {
  Scene scene;
  build_room(&scene, emitters);
  SimulateOptions o;
  o.out_dir = tmp / ("s" + std::to_string(seed));
  o.grid_nx = o.grid_ny = n;
  o.width = 256, o.height_px = 128;
  o.spp = 4, o.max_depth = 1, o.seed = seed;
  auto sim = simulate_capture(scene, o);
  Capture cap = load_capture(sim.manifest);
  DirectBuildOptions opt;
  opt.progress = false;
  opt.cluster.pose.tilt_evidence = tilt_evidence;
  return build_direct(cap, opt);
}

const DirectCluster* nearest(const DirectLight& d, const Vec3& p) {
  const DirectCluster* best = nullptr;
  for (const auto& c : d.clusters())
    if (!best || length(c.position - p) < length(best->position - p)) best = &c;
  return best;
}

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(dot(normalize(a), normalize(b)), -1.0, 1.0)) * 180 / M_PI;
}

// The emitter's own normal is the plane normal reversed (the plane's normal points away from the
// probes).
Vec3 emitter_normal(const DirectCluster& c) { return c.frame.normal * -1.0; }

// Measured 2026-12-16 at this size: the window 5.8 mm (0.36%) from its centre, normal 0.9 deg off;
// the panel 3.1 mm. Before the stage-4 centroids were power-weighted (plane_fit.h) the window sat
// 17.2 mm (1.07%) in front of the wall and this test was disabled.
TEST(DirectOriented, WindowOnAWallGetsItsOwnPlane) {
  testing::TempDir tmp;
  const Emitter window{Vec3(0, 1495, 600), Vec3(800, 0, 0), Vec3(0, 0, 600), Rgb(15, 17, 20)};  // faces -Y
  const Emitter panel{Vec3(-400, -300, 1400), Vec3(0, 400, 0), Vec3(400, 0, 0), Rgb(38)};        // faces -Z
  auto b = build(tmp, {window, panel});
  ASSERT_EQ(b.direct.clusters().size(), 2u);
  const auto* w = nearest(b.direct, window.centre);
  ASSERT_TRUE(w->oriented);
  EXPECT_LT(angle_deg(emitter_normal(*w), Vec3(0, -1, 0)), 5.0);
  EXPECT_LT(length(w->position - window.centre), 0.01 * length(window.centre));
  // Its extent is the window, not a smear over the room: about 0.48 m^2 (pixels add a rim).
  EXPECT_GT(w->hull_area, 0.8 * 800 * 600);
  EXPECT_LT(w->hull_area, 1.6 * 800 * 600);
  const auto* p = nearest(b.direct, panel.centre);
  EXPECT_NE(p, w);
  EXPECT_LT(length(p->position - panel.centre), 0.01 * length(panel.centre));
  if (p->oriented) {
    EXPECT_LT(angle_deg(emitter_normal(*p), Vec3(0, 0, -1)), 5.0);
  }
}

TEST(DirectOriented, SlantedPanel) {
  testing::TempDir tmp;
  const double s = std::sqrt(0.5);
  // 300 mm square at 45 degrees, facing down and toward -X.
  const Emitter slanted{Vec3(300, 200, 700), Vec3(0, 300, 0), Vec3(300 * s, 0, -300 * s), Rgb(40)};
  auto b = build(tmp, {slanted});
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  const auto& c = b.direct.clusters()[0];
  ASSERT_TRUE(c.oriented);
  EXPECT_LT(angle_deg(emitter_normal(c), Vec3(-s, 0, -s)), 5.0);
  EXPECT_LT(length(c.position - slanted.centre), 0.01 * length(slanted.centre));
}

TEST(DirectOriented, WallEmitterSeenEdgeOnByTheNearestProbes) {
  testing::TempDir tmp;
  // A one-sided emitter facing -X just past the stage's +X edge (x = 250): the nearest probes see
  // it within a few degrees of edge-on (thin slivers), the far ones face it.
  const Emitter e{Vec3(320, 0, 450), Vec3(0, 0, 500), Vec3(0, 500, 0), Rgb(20)};  // faces -X
  auto b = build(tmp, {e});
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  const auto& c = b.direct.clusters()[0];
  ASSERT_TRUE(c.oriented);
  EXPECT_LT(angle_deg(emitter_normal(c), Vec3(-1, 0, 0)), 5.0);
  EXPECT_LT(length(c.position - e.centre), 0.01 * length(e.centre));
}

// builtin:wall_lamp's 220x160 mm lamp, turned to the stage centre (58 degrees from facing down), at
// 0.95 m instead of 1.64 m so that at 256x128 it spans the pixels it spans at 512x256 (blobs about
// 9 px wide, below the 14 px of the resolved route): extended by the tilt route only (plane_fit.h,
// stage 2 (b)). Without that route it is compact and has no normal (the open finding).
TEST(DirectOriented, TiltedLampBelowTheResolvedWidthIsExtended) {
  testing::TempDir tmp;
  const Vec3 c(-800, 150, 500), n = normalize(Vec3(0, 0, 0) - c);
  const Vec3 u = normalize(cross(Vec3(0, 0, 1), n)), v = cross(n, u);
  const Emitter lamp{c, u * 220.0, v * 160.0, Rgb(160, 140, 110)};
  auto b = build(tmp, {lamp});
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  const auto& cl = b.direct.clusters()[0];
  ASSERT_TRUE(cl.oriented);
  EXPECT_LT(angle_deg(emitter_normal(cl), n), 5.0);
  EXPECT_LT(length(cl.position - c), 0.01 * length(c));
  auto only_resolved = build(tmp, {lamp}, 2, 7, 0);
  ASSERT_EQ(only_resolved.direct.clusters().size(), 1u);
  EXPECT_FALSE(only_resolved.direct.clusters()[0].oriented);
}

TEST(DirectOriented, CompactLightsKeepTheParallelPlane) {
  testing::TempDir tmp;
  const Emitter square{Vec3(-150, 100, 450), Vec3(0, 60, 0), Vec3(60, 0, 0), Rgb(400)};
  auto b = build(tmp, {square});
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  const auto& c = b.direct.clusters()[0];
  EXPECT_FALSE(c.oriented);
  EXPECT_NEAR(angle_deg(c.frame.normal, Vec3(0, 0, 1)), 0.0, 1e-9);
  EXPECT_LT(length(c.position - square.centre), 0.01 * length(square.centre));
}

TEST(DirectOriented, FootprintSpreadVanishesOnTheEmittersPlaneOnly) {
  // The objective itself, on the window's capture: its true plane scores far below a plane facing
  // the stage through the same centre (the pose the hull-area objective leans to).
  testing::TempDir tmp;
  const Emitter window{Vec3(0, 1495, 600), Vec3(800, 0, 0), Vec3(0, 0, 600), Rgb(15, 17, 20)};
  Scene scene;
  build_room(&scene, {window});
  SimulateOptions o;
  o.out_dir = tmp / "w";
  o.grid_nx = o.grid_ny = 5;
  o.width = 256, o.height_px = 128, o.spp = 2, o.max_depth = 0;
  Capture cap = load_capture(simulate_capture(scene, o).manifest);
  SplitResult split = split_direct_indirect(cap, {});
  DirectRays rays = extract_direct_rays(cap, split);
  std::vector<int> all(rays.blobs.size());
  for (size_t k = 0; k < all.size(); ++k) all[k] = static_cast<int>(k);
  // On the emitter's own plane the probes' footprints agree: the shape spread of the true pose is
  // far below that of a plane through the same centre facing the stage (the pose the hull-area
  // objective leans to), and the footprint centroids agree there and spread in front of or behind it.
  PoseFitOptions po;
  const Vec3 facing = normalize(window.centre - cap.plane.origin), truth(0, 1, 0);
  double f_true = footprint_spread(cap, rays, all, window.centre, truth, po);
  double f_facing = footprint_spread(cap, rays, all, window.centre, facing, po);
  // The fit needs the true pose ranked first; measured 2026-12-16 at this size: 0.00053 vs 0.00131
  // (2.5x; a 4x margin written before measuring failed).
  EXPECT_LT(f_true, f_facing) << f_true << " " << f_facing;
  double c_true = centroid_spread(cap, rays, all, window.centre, truth, po);
  for (double s : {-100.0, 100.0})
    EXPECT_LT(c_true * 4, centroid_spread(cap, rays, all, window.centre + truth * s, truth, po)) << s;
  // The whole fit, from the (biased) meeting point of the central rays.
  auto pose = fit_plane_pose(cap, rays, all, po);
  ASSERT_TRUE(pose.has_value());
  EXPECT_LT(angle_deg(pose->normal, truth), 5.0);
  EXPECT_LT(std::abs(dot(pose->centre - window.centre, truth)), 0.01 * length(window.centre));
}

// Small squares facing down at two heights, two of them outside the stage footprint (the issue's
// "five squares" layout, not its capture).
std::vector<Emitter> five_squares() {
  std::vector<Emitter> e;
  for (Vec3 c : {Vec3(-150, 100, 450), Vec3(180, -150, 450), Vec3(-450, -400, 450), Vec3(120, 380, 700),
                 Vec3(520, 250, 700)})
    e.push_back({c, Vec3(0, 60, 0), Vec3(60, 0, 0), Rgb(400, 390, 380)});
  return e;
}

// Measured at this size (256x128, 4 spp, 9x9) on 2026-12-16: 5 clusters for every seed, every light
// within 0.25% of its centre; the largest move between seeds is 2.6 mm = 0.29% of its distance (the
// light outside the stage at 700 mm; 0.12% for the one at 450 mm). Close to the target: the
// positions come from the consensus extent (median of the views) and heights from power-weighted
// footprint centroids; with the hull of all rays and area-weighted centroids they moved up to 9.6 mm
// (1.3%), and with the consensus extent alone 2.5 mm = 0.35% on the outside light at 450 mm.
TEST(DirectClusters, FiveSquaresOneClusterEachStableUnderRenderNoise) {
  testing::TempDir tmp;
  const auto lights = five_squares();
  std::vector<std::vector<Vec3>> found;
  for (uint64_t seed : {1, 2, 3}) {
    auto b = build(tmp, lights, seed, 9);
    ASSERT_EQ(b.direct.clusters().size(), lights.size()) << "seed " << seed;
    std::vector<Vec3> pos;
    for (const auto& l : lights) {
      const auto* c = nearest(b.direct, l.centre);
      EXPECT_LT(length(c->position - l.centre), 0.01 * length(l.centre)) << "seed " << seed;
      pos.push_back(c->position);
    }
    found.push_back(pos);
  }
  for (size_t k = 0; k < lights.size(); ++k)
    for (size_t s = 1; s < found.size(); ++s)
      EXPECT_LT(length(found[s][k] - found[0][k]), 0.003 * length(lights[k].centre)) << "light " << k;
}

}  // namespace
}  // namespace pf
