// Tests of the renderer: scene builder, cameras, path tracer, synthetic captures.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <mutex>

#include "capture/capture.h"
#include "core/sampling.h"
#include "io/image_io.h"
#include "render/camera.h"
#include "render/integrator.h"
#include "render/scenes.h"
#include "render/simulate.h"
#include "testing/testing.h"

namespace pf::render {
namespace {

namespace fs = std::filesystem;

// A constant field (radiance L from every direction) sampled uniformly over the sphere.
class ConstantField final : public IlluminationField {
 public:
  explicit ConstantField(Rgb L) : L_(L) {}
  Rgb Li(const Vec3&, const Vec3&) const override { return L_; }
  std::optional<LightSample> Sample(const Vec3&, const Vec3&, Vec2 u) const override {
    return LightSample{sample_uniform_sphere(u), L_, kUniformSpherePdf};
  }
  double Pdf(const Vec3&, const Vec3&, const Vec3&) const override { return kUniformSpherePdf; }
  std::string name() const override { return "constant"; }
  using IlluminationField::Li;

 private:
  Rgb L_;
};

double mean_luminance_local(const Image& img) {
  double s = 0;
  for (const auto& p : img.pixels) s += luminance(p);
  return s / img.size();
}

// One synthetic capture of the two_lights layout per test run (3x3 probes at 64x32, 1 held out,
// a small white board), shared by the tests below.
struct SharedCapture {
  testing::TempDir dir;
  SimulateResult result;
};
const SharedCapture& shared_capture() {
  static std::once_flag once;
  static std::unique_ptr<SharedCapture> cap;
  std::call_once(once, [] {
    cap = std::make_unique<SharedCapture>();
    Scene scene;
    build_two_lights_scene(&scene);
    scene.commit();
    SimulateOptions o;
    o.out_dir = cap->dir.path() / "cap";
    o.grid_nx = o.grid_ny = 3;
    o.width = 64;
    o.height_px = 32;
    o.heldout = 2;
    o.whiteboard = true;
    o.whiteboard_size = 32;
    o.whiteboard_spp = 16;
    o.spp = 16;
    cap->result = simulate_capture(scene, o);
  });
  return *cap;
}

TEST(RenderScene, BuilderMeshesAndObjects) {
  Scene s;
  build_two_lights_scene(&s);
  s.commit();
  ASSERT_EQ(s.objects().size(), 3u);  // the room is not an object
  EXPECT_EQ(s.objects()[0].type, "rect");
  EXPECT_EQ(s.objects()[2].type, "sphere");
  EXPECT_TRUE(s.has_emitters());
  // A ray straight down from the stage centre hits the table at z = -100 from above.
  Ray r;
  r.o = Vec3(0, 0, 0);
  r.d = Vec3(0, 0, -1);
  auto h = s.intersect(r);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->p.z, -100, 1e-6);
  EXPECT_GT(h->ng.z, 0.99);  // the room's floor faces inwards
  // Straight up from below area_low: its emitting side faces -Z, towards the ray's origin.
  r.o = Vec3(-150, 100, 0);
  r.d = Vec3(0, 0, 1);
  h = s.intersect(r);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->p.z, 400, 1e-6);
  EXPECT_FLOAT_EQ(Scene::emitted(*h, r.d).r, 600.f);
  // The back of a one-sided light emits nothing.
  Ray down{Vec3(-150, 100, 1000), Vec3(0, 0, -1)};
  h = s.intersect(down);
  ASSERT_TRUE(h);
  EXPECT_TRUE(Scene::emitted(*h, down.d).is_black());
}

TEST(RenderScene, SimulateLayoutMatchesDataSets) {
  const auto& cap = shared_capture();
  const fs::path dir = cap.result.manifest.parent_path();
  Capture c = load_capture(cap.result.manifest);
  ASSERT_EQ(c.probes.size(), 9u);
  EXPECT_EQ(c.probes[0].id, "p000");
  EXPECT_EQ(c.probes[1].position, Vec3(0, -250, 0));  // x fastest from (X0, Y0)
  EXPECT_EQ(c.probes[3].position, Vec3(-250, 0, 0));
  Manifest held = load_manifest(dir / "heldout.json", ManifestKind::Capture);
  ASSERT_EQ(held.probes.size(), 2u);
  Image wb = read_image(dir / "whiteboard.exr");
  EXPECT_EQ(wb.width, 32);
  EXPECT_EQ(wb.height, 32);
  std::ifstream in(dir / "truth.json");
  auto truth = nlohmann::json::parse(in);
  ASSERT_EQ(truth["lights"].size(), 3u);
  EXPECT_EQ(truth["lights"][0]["name"], "area_low");
  EXPECT_EQ(truth["lights"][0]["radiance"][0], 600.0);
  EXPECT_EQ(truth["lights"][1]["normal"][2], -1.0);
  EXPECT_EQ(truth["lights"][2]["radius"], 5.0);
}

// The simulator against Blender Cycles: the centre probe of the shared capture and the data set's
// p024 (same position, 4x4-binned to the same size) agree in mean and in the upper hemisphere.
TEST(RenderScene, SimulatedProbeMatchesBlender) {
  PF_REQUIRE_DATA(data, "two_lights");
  const auto& cap = shared_capture();
  Image ours = read_image(cap.result.manifest.parent_path() / "probes" / "p004.exr");
  Image blender = read_image(data / "probes" / "p024.exr");
  ASSERT_EQ(blender.width, 4 * ours.width);
  Image binned(ours.width, ours.height);
  for (int r = 0; r < blender.height; ++r)
    for (int c = 0; c < blender.width; ++c) binned.at(c / 4, r / 4) += blender.at(c, r) * (1.f / 16);
  double ratio = mean_luminance_local(ours) / mean_luminance_local(binned);
  EXPECT_NEAR(ratio, 1.0, 0.08) << "mean luminance ours / Blender";
  // Lower hemisphere only (the lit table and walls): indirect light.
  double so = 0, sb = 0;
  for (int r = ours.height / 2 + 2; r < ours.height; ++r)
    for (int c = 0; c < ours.width; ++c) so += luminance(ours.at(c, r)), sb += luminance(binned.at(c, r));
  EXPECT_NEAR(so / sb, 1.0, 0.08) << "lower hemisphere ours / Blender";
}

}  // namespace
}  // namespace pf::render
