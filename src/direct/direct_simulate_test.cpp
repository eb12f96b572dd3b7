// Direct illumination on path-traced captures (render/simulate.h): an area light and a small
// spherical light at different heights, a board casting a hard shadow over half the stage.
#include <gtest/gtest.h>

#include <cmath>

#include "capture/capture.h"
#include "direct/direct_builder.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/nonuniform_field.h"
#include "field/probe_fields.h"
#include "render/scene.h"
#include "render/simulate.h"
#include "segment/fill.h"
#include "testing/testing.h"

namespace pf {
namespace {
using namespace pf::render;

const Vec3 kRect(0, 60, 400), kSphere(150, -120, 550);

void build_scene(Scene* s) {
  Material wall = Material::lambertian(Rgb(0.5f));
  s->add_room(Vec3(-900, -900, -100), Vec3(900, 900, 1200), wall, wall, wall);
  Material e;
  e.emission = Rgb(500.0f, 480.0f, 450.0f);
  // Facing -Z (u x v = -Z).
  s->add_rect(kRect, Vec3(60, 0, 0), Vec3(0, -60, 0), e, "rect");
  Material b;
  b.emission = Rgb(8000.0f);
  s->add_sphere(kSphere, 10, b, "ball", 24);
  // The board: x < 0, at z = 200 (a thin box), black.
  s->add_box(Vec3(-1000, -1000, 198), Vec3(0, 1000, 202), Material::lambertian(Rgb(0.02f)), "board");
  s->mark_occluder();
  s->commit();
}

SimulateResult simulate(const std::filesystem::path& dir, std::vector<ProbeEntry> positions) {
  Scene scene;
  build_scene(&scene);
  SimulateOptions o;
  o.out_dir = dir;
  o.grid_nx = o.grid_ny = 5;
  o.positions = std::move(positions);
  o.width = 256;
  o.height_px = 128;
  o.spp = 4;
  o.max_depth = 1;
  return simulate_capture(scene, o);
}

TEST(DirectSimulate, AreaAndSphereLightsWithHardShadow) {
  testing::TempDir tmp;
  auto train = simulate(tmp / "train", {});
  auto cap = std::make_shared<Capture>(load_capture(train.manifest));
  DirectBuildOptions opt;
  opt.progress = false;
  auto b = build_direct(*cap, opt);
  // Two compact lights: two clusters (the board hides the ball from some probes and the rect
  // from others; each stays one cluster).
  ASSERT_EQ(b.direct.clusters().size(), 2u);
  for (const Vec3& t : {kRect, kSphere}) {
    double best = INFINITY;
    for (const auto& c : b.direct.clusters()) best = std::min(best, length(c.position - t));
    EXPECT_LT(best, 0.01 * length(t)) << "light at " << t.x << "," << t.y << "," << t.z;
  }
  // Held-out probes deep in the rect's shadow (x = -190: both probe columns around it are dark)
  // and in its light (x = +190): the field keeps the shadow; in the light it shows one light where
  // the uniform field shows ghosts.
  std::vector<ProbeEntry> held(2);
  held[0].id = "dark", held[0].position = Vec3(-190, 30, 0);
  held[1].id = "lit", held[1].position = Vec3(190, 30, 0);
  auto truth = simulate(tmp / "held", held);
  auto tcap = load_capture(truth.manifest);
  auto icap = std::make_shared<Capture>(indirect_capture(*cap, b.used_masks));
  NonUniformField nu(std::make_shared<DirectLight>(b.direct), std::make_shared<UniformLightField>(icap), 0.5);
  UniformLightField uni(cap);
  SphereMap map(Projection::Equirect, 256, 128);
  // The rect's direction from the dark probe: no direct light there.
  const Vec3 pd = tcap.probes[0].position;
  EXPECT_TRUE(b.direct.Li(pd, normalize(kRect - pd)).is_black());
  EXPECT_FALSE(b.direct.Li(tcap.probes[1].position, normalize(kRect - tcap.probes[1].position)).is_black());
  auto e_nu = probe_errors(predict_probe(nu, tcap.probes[1].position, map), tcap.probes[1].image.to_image(), map);
  auto e_uni = probe_errors(predict_probe(uni, tcap.probes[1].position, map), tcap.probes[1].image.to_image(), map);
  ASSERT_TRUE(e_nu.direct && e_uni.direct);
  EXPECT_LT(*e_nu.direct, 0.5 * *e_uni.direct);
}

}  // namespace
}  // namespace pf
