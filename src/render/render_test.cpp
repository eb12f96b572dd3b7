// Tests of the renderer: scene builder, cameras, path tracer, synthetic captures.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <algorithm>
#include <map>
#include <mutex>

#include <tbb/global_control.h>

#include "capture/capture.h"
#include "core/sphere_map.h"
#include "field/field_factory.h"
#include "indirect/indirect_light.h"
#include "io/pfield.h"
#include "render/bsdf.h"
#include "render/gltf_scene.h"
#include "render/preview.h"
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

// simulate builtin:two_lights with the registry's layout (no layout options) writes the data set's
// layout: the same probe ids and positions, held-out count, white-board geometry and, field by field,
// the same truth.json (lights, room, stage, grid). Only the resolution and spp differ (tiny here).
TEST(RenderScene, SimulateLayoutMatchesDataSets) {
  PF_REQUIRE_DATA(data, "two_lights");
  testing::TempDir tmp;
  const fs::path dir = tmp / "sim";
  auto r = testing::run_cli({"-q", "simulate", "builtin:two_lights", "--size", "4x2", "--spp", "1", "--heldout", "8",
                             "--whiteboard", "--whiteboard-size", "8", "--whiteboard-spp", "1", "-o", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto read = [](const fs::path& p) { return nlohmann::json::parse(std::ifstream(p)); };
  const auto ours = read(dir / "truth.json"), theirs = read(data / "truth.json");

  Manifest m = load_manifest(dir / "manifest.json"), md = load_manifest(data / "manifest.json");
  ASSERT_EQ(m.probes.size(), md.probes.size());
  for (size_t i = 0; i < m.probes.size(); ++i) {
    EXPECT_EQ(m.probes[i].id, md.probes[i].id);
    EXPECT_LT(length(m.probes[i].position - md.probes[i].position), 1e-9) << m.probes[i].id;
  }
  EXPECT_EQ(load_manifest(dir / "heldout.json", ManifestKind::Capture).probes.size(),
            load_manifest(data / "heldout.json", ManifestKind::Capture).probes.size());

  for (const char* key : {"units", "capture_plane_z", "stage", "floor_z", "room", "occluders"})
    EXPECT_EQ(ours[key], theirs[key]) << key;
  EXPECT_EQ(ours["grid"]["n"], theirs["grid"]["n"]);
  EXPECT_NEAR(ours["grid"]["spacing_mm"].get<double>(), theirs["grid"]["spacing_mm"].get<double>(), 1e-9);
  EXPECT_EQ(ours["grid"]["order"], theirs["grid"]["order"]);
  for (const char* key : {"albedo", "plane_z", "extent"}) EXPECT_EQ(ours["whiteboard"][key], theirs["whiteboard"][key]) << key;

  // Lights field by field: every field the data set gives, with its value; ours may add only a
  // sphere's one_sided = false (a sphere emits outwards either way).
  ASSERT_EQ(ours["lights"].size(), theirs["lights"].size());
  for (size_t i = 0; i < ours["lights"].size(); ++i) {
    const auto &a = ours["lights"][i], &b = theirs["lights"][i];
    for (const auto& [key, value] : b.items()) EXPECT_EQ(a.value(key, nlohmann::json()), value) << "light " << i << " " << key;
    for (const auto& [key, value] : a.items())
      if (!b.contains(key)) {
        EXPECT_TRUE(key == "one_sided" && a["type"] == "sphere" && value == false) << "light " << i << " extra " << key;
      }
  }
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
  // Light pixels (above 50x the median, as eval's direct split) hold a sub-pixel sphere whose
  // 16-sample coverage is noisy: compare their total loosely and the rest tightly.
  std::vector<float> ys;
  for (const auto& p : binned.pixels) ys.push_back(luminance(p));
  std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
  const double thresh = 50 * ys[ys.size() / 2];
  double light_o = 0, light_b = 0, rest_o = 0, rest_b = 0, low_o = 0, low_b = 0;
  for (int r = 0; r < ours.height; ++r)
    for (int c = 0; c < ours.width; ++c) {
      double yo = luminance(ours.at(c, r)), yb = luminance(binned.at(c, r));
      if (yo > thresh || yb > thresh) light_o += yo, light_b += yb;
      else rest_o += yo, rest_b += yb;
      if (r >= ours.height / 2 + 2) low_o += yo, low_b += yb;  // the lit table and walls
    }
  EXPECT_NEAR(light_o / light_b, 1.0, 0.3) << "light pixels ours / Blender";
  EXPECT_NEAR(rest_o / rest_b, 1.0, 0.1) << "other pixels ours / Blender";
  EXPECT_NEAR(low_o / low_b, 1.0, 0.08) << "lower hemisphere ours / Blender";

  // The white board (32x32 here, 256x256 in the data set: 8x8 bins), per quadrant.
  Image wb = read_image(cap.result.manifest.parent_path() / "whiteboard.exr");
  Image wbb = read_image(data / "whiteboard.exr");
  ASSERT_EQ(wbb.width, 8 * wb.width);
  double q_o[4] = {0, 0, 0, 0}, q_b[4] = {0, 0, 0, 0};
  for (int r = 0; r < wbb.height; ++r)
    for (int c = 0; c < wbb.width; ++c) q_b[(r * 2 / wbb.height) * 2 + c * 2 / wbb.width] += luminance(wbb.at(c, r)) / 64;
  for (int r = 0; r < wb.height; ++r)
    for (int c = 0; c < wb.width; ++c) q_o[(r * 2 / wb.height) * 2 + c * 2 / wb.width] += luminance(wb.at(c, r));
  for (int q = 0; q < 4; ++q) EXPECT_NEAR(q_o[q] / q_b[q], 1.0, 0.05) << "white board quadrant " << q;
}

// White furnace: in a constant field L, a convex diffuse object returns albedo x L, a perfect mirror
// returns L, and no material creates energy.
TEST(RenderPathTracer, WhiteFurnace) {
  const Rgb L(1.0f, 0.5f, 0.25f);
  ConstantField field(L);
  struct Case {
    Material m;
    double lo, hi;  // bounds on the returned fraction of L (luminance)
  };
  std::vector<Case> cases{{Material::lambertian(Rgb(0.6f)), 0.6, 0.6},
                          {Material::mirror(), 1.0, 1.0},
                          {Material::conductor(Rgb(1.f), 0.4), 0.85, 1.0},
                          {Material::dielectric(1.5, 0), 0.93, 1.0},
                          {Material::dielectric(1.5, 0.3), 0.85, 1.0}};
  for (const auto& c : cases) {
    Scene s;
    s.add_sphere(Vec3(0, 0, 0), 50, c.m, "ball", 96);
    s.commit();
    RenderOptions ro;
    ro.max_depth = 8;
    PathTracer pt(s, &field, ro);
    Rng rng(7, 1);
    double sum = 0;
    const int n = 40000;
    for (int i = 0; i < n; ++i) {
      // Rays from a sphere of radius 200 towards random points of the ball's central disc.
      Vec3 o = sample_uniform_sphere({rng.uniform(), rng.uniform()}) * 200.0;
      Vec3 t, b;
      coordinate_system(normalize(-o), &t, &b);
      Vec2 d = sample_uniform_disk_concentric({rng.uniform(), rng.uniform()});
      Vec3 target = (t * d.x + b * d.y) * 40.0;
      Ray r{o, normalize(target - o)};
      sum += luminance(pt.Li(r, rng));
    }
    double frac = sum / n / luminance(L);
    EXPECT_GE(frac, c.lo - 0.01) << "kind " << int(Bsdf(c.m, Vec3(), Vec3(0, 0, 1), Vec3(0, 0, 1)).kind());
    EXPECT_LE(frac, c.hi + 0.01) << "kind " << int(Bsdf(c.m, Vec3(), Vec3(0, 0, 1), Vec3(0, 0, 1)).kind());
  }
}

// A small emissive sphere over a board: the board's radiance is albedo/pi x L pi (r/d)^2 (the
// irradiance of a sphere seen straight overhead), from next-event estimation by power.
TEST(RenderPathTracer, SmallEmitterIrradiance) {
  Scene s;
  const double r = 5, d = 400;
  const Rgb L(15000.f);
  s.add_sphere(Vec3(0, 0, d), r, Material::emitter(L, true), "point", 64);
  s.commit();
  RenderOptions ro;
  ro.max_depth = 0;
  PathTracer pt(s, nullptr, ro);
  Rng rng(3, 9);
  const Material board = Material::lambertian(Rgb(0.8f));
  double sum = 0;
  const int n = 40000;
  for (int i = 0; i < n; ++i) sum += pt.Lo(Vec3(0, 0, 0), Vec3(0, 0, 1), board, Vec3(0, 0, 1), rng).r;
  double expected = 0.8 / kPi * L.r * kPi * (r / d) * (r / d);
  EXPECT_NEAR(sum / n / expected, 1.0, 0.02);
}

// --no-caustics: a floor that sees a lamp only through a mirror gets light from it without the
// flag and none with it (diffuse -> mirror -> light is dropped).
TEST(RenderPathTracer, NoCausticsDropsDiffuseMirrorLight) {
  Scene s;
  s.add_rect(Vec3(0, 0, 0), Vec3(1000, 0, 0), Vec3(0, 1000, 0), Material::lambertian(Rgb(0.5f)), "floor");
  s.add_rect(Vec3(0, 0, 100), Vec3(0, 400, 0), Vec3(400, 0, 0), Material::mirror(), "mirror");  // faces down
  s.add_rect(Vec3(0, 0, 50), Vec3(50, 0, 0), Vec3(0, 50, 0), Material::emitter(Rgb(100.f)), "lamp");  // faces up
  s.commit();
  const Material floor = Material::lambertian(Rgb(0.5f));
  for (bool no_caustics : {false, true}) {
    RenderOptions ro;
    ro.no_caustics = no_caustics;
    PathTracer pt(s, nullptr, ro);
    Rng rng(1, 2);
    double sum = 0;
    for (int i = 0; i < 20000; ++i) sum += pt.Lo(Vec3(60, 0, 1e-3), Vec3(0, 0, 1), floor, Vec3(0, 0, 1), rng).r;
    if (no_caustics) EXPECT_EQ(sum, 0.0);
    else EXPECT_GT(sum / 20000, 0.01);
  }
}

// Monte Carlo error falls like 1/sqrt(spp): 16x the samples, a quarter of the RMSE.
TEST(RenderPathTracer, ErrorFallsAsInverseSqrtSpp) {
  Scene s;
  s.add_sphere(Vec3(0, 0, 40), 40, Material::lambertian(Rgb(0.8f)), "ball", 48);
  s.add_rect(Vec3(0, 0, 0), Vec3(600, 0, 0), Vec3(0, 600, 0), Material::lambertian(Rgb(0.5f)), "ground");
  s.add_rect(Vec3(60, 40, 300), Vec3(0, 60, 0), Vec3(60, 0, 0), Material::emitter(Rgb(300.f)), "lamp");
  s.commit();
  ConstantField sky(Rgb(0.3f));
  auto cam = PerspectiveCamera::look_at(Vec3(0, -400, 150), Vec3(0, 0, 30), Vec3(0, 0, 1), 0.8, 24, 18);
  auto render = [&](int spp, uint64_t seed) {
    RenderOptions ro;
    ro.spp = spp;
    ro.seed = seed;
    ro.max_depth = 2;
    return PathTracer(s, &sky, ro).render(cam);
  };
  Image ref = render(2048, 99);
  std::vector<double> err;
  for (int spp : {4, 64}) {
    // Average the squared error over a few seeds so the ratio itself is stable.
    double e = 0;
    for (uint64_t seed = 1; seed <= 3; ++seed) e += std::pow(relative_rmse(render(spp, seed), ref), 2);
    err.push_back(std::sqrt(e / 3));
  }
  double ratio = err[0] / err[1];
  EXPECT_GT(ratio, 4.0 * 0.75) << err[0] << " " << err[1];
  EXPECT_LT(ratio, 4.0 * 1.3) << err[0] << " " << err[1];
}

// Same image whatever the thread count (per-pixel random streams): one thread against four.
TEST(RenderPathTracer, DeterministicAcrossThreadCounts) {
  Scene s;
  build_two_lights_scene(&s);
  s.commit();
  ProbeCamera cam(Vec3(10, 20, 0), SphereMap(Projection::Equirect, 64, 32));
  RenderOptions ro;
  ro.spp = 16;  // rows of about a millisecond: enough for every thread to take some
  ro.seed = 5;
  PathTracer pt(s, nullptr, ro);
  Image a, b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    a = pt.render(cam);
  }
  EXPECT_GT(testing::run_on_threads(4, [&] { b = pt.render(cam); }), 1) << "the second render was not parallel";
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.pixels[i], b.pixels[i]) << "pixel " << i;
}

// The probe camera uses exactly SphereMap's projection: an empty scene in an analytic field renders
// the analytic probe, and a small emitter lands on the pixel SphereMap assigns to its direction,
// with or without a camera rotation.
TEST(RenderCamera, EquirectMatchesProbeProjection) {
  auto radiance = [](const Vec3&, const Vec3& w) {
    return Rgb(float(1.5 + w.x), float(1.5 + 0.7 * w.y), float(1.2 + w.z * w.z));
  };
  class AnalyticField final : public IlluminationField {
   public:
    explicit AnalyticField(testing::RadianceFn f) : f_(std::move(f)) {}
    Rgb Li(const Vec3& x, const Vec3& w) const override { return f_(x, w); }
    std::optional<LightSample> Sample(const Vec3& x, const Vec3&, Vec2 u) const override {
      Vec3 w = sample_uniform_sphere(u);
      return LightSample{w, f_(x, w), kUniformSpherePdf};
    }
    double Pdf(const Vec3&, const Vec3&, const Vec3&) const override { return kUniformSpherePdf; }
    std::string name() const override { return "analytic"; }
    using IlluminationField::Li;

   private:
    testing::RadianceFn f_;
  };
  AnalyticField field(radiance);
  Scene empty;
  empty.commit();
  const SphereMap map(Projection::Equirect, 64, 32);
  RenderOptions ro;
  ro.spp = 1;  // one jittered sample: within a pixel of the centre value for this smooth field
  Image img = PathTracer(empty, &field, ro).render(ProbeCamera(Vec3(), map));
  Image ref = testing::analytic_probe(Vec3(), 64, 32, radiance);
  EXPECT_LT(relative_rmse(img, ref), 0.02);

  // A 40 mm square at 1 m, centred on pixel (41, 9) (camera frame): inside that pixel only.
  const Vec3 cam_dir = map.pixel_direction(41, 9);
  for (bool rotated : {false, true}) {
    Mat3 R = Mat3::identity();
    if (rotated) R = Mat3{{0, -1, 0, 1, 0, 0, 0, 0, 1}};  // camera x looks along world +Y
    const Vec3 dir = R * cam_dir;
    Scene s;
    Vec3 u, v;
    coordinate_system(-dir, &u, &v);
    s.add_rect(dir * 1000.0, u * 40.0, v * 40.0, Material::emitter(Rgb(100.f)), "dot");
    s.commit();
    RenderOptions r4;
    r4.spp = 64;
    Image im = PathTracer(s, nullptr, r4).render(ProbeCamera(Vec3(), map, R));
    size_t best = 0;
    for (size_t i = 0; i < im.size(); ++i)
      if (luminance(im.pixels[i]) > luminance(im.pixels[best])) best = i;
    EXPECT_EQ(best, 9u * 64 + 41) << (rotated ? "rotated" : "identity");
    EXPECT_EQ(best, map.pixel_index(R.transposed() * dir));
  }
}

// Each capture field's Sample draws directions with exactly the density its Pdf reports (chi-square
// over an equirect binning of the sphere, expected counts from integrating Pdf over each bin). The
// bins are half a probe texel (64 x 32 on 32 x 16 probes), so a sampler that lands in the wrong
// texel, or in the wrong part of the right one, shows.
TEST(RenderFields, SampleMatchesPdfChiSquare) {
  testing::TempDir dir;
  auto radiance = [](const Vec3& p, const Vec3& w) {
    // Two soft "lights" whose directions move with the probe position, over a dim gradient.
    Vec3 l1 = normalize(Vec3(200, 100, 400) - p), l2 = normalize(Vec3(-150, -200, 250) - p);
    double a = std::exp(40 * (dot(w, l1) - 1)), b = std::exp(20 * (dot(w, l2) - 1));
    return Rgb(float(0.2 + 0.1 * w.z + 50 * a + 20 * b));
  };
  std::vector<Vec3> pos;
  for (int iy = 0; iy < 3; ++iy)
    for (int ix = 0; ix < 3; ++ix) pos.emplace_back(-100 + 100 * ix, -100 + 100 * iy, 0);
  auto manifest = testing::write_analytic_capture(dir.path(), pos, 32, 16, radiance);
  auto cap = std::make_shared<const Capture>(load_capture(manifest));
  const SphereMap bins(Projection::Equirect, 64, 32);
  for (std::string name : {"single", "nearest", "uniform"}) {
    auto field = make_capture_field(cap, FieldRequest{name, ""});
    for (Vec3 n : {Vec3(0, 0, 1), Vec3()}) {
      const Vec3 x(20, -30, -50);
      std::vector<double> expected(bins.width() * bins.height(), 0.0), observed(expected.size(), 0.0);
      const int sub = 8;
      for (int r = 0; r < bins.height(); ++r)
        for (int c = 0; c < bins.width(); ++c) {
          double s = 0;
          for (int j = 0; j < sub; ++j)
            for (int i = 0; i < sub; ++i) {
              double px = c + (i + 0.5) / sub, py = r + (j + 0.5) / sub;
              s += field->Pdf(x, n, *bins.direction(px, py)) * bins.jacobian(px, py);
            }
          expected[r * bins.width() + c] = s / (sub * sub);
        }
      double total_p = 0;
      for (double e : expected) total_p += e;
      EXPECT_NEAR(total_p, 1.0, 0.01) << name << ": Pdf does not integrate to one";
      const int N = 100000;
      Rng rng(11, 3);
      int valid = 0;
      for (int k = 0; k < N; ++k) {
        auto ls = field->Sample(x, n, {rng.uniform(), rng.uniform()});
        if (!ls) continue;
        ++valid;
        EXPECT_NEAR(ls->pdf, field->Pdf(x, n, ls->w), 1e-6 * ls->pdf + 1e-12) << name;
        observed[bins.pixel_index(ls->w)] += 1;
      }
      for (double& e : expected) e *= valid;  // densities per bin -> expected counts
      auto chi = testing::chi_square(observed, expected);
      EXPECT_LT(chi.z, 3.7) << name << " chi2 " << chi.chi2 << " dof " << chi.dof;  // p ~ 1e-4
    }
  }
}

TEST(RenderGltf, RelightSceneLoads) {
  PF_REQUIRE_DATA(data, "two_lights/relight");
  Scene s;
  auto g = load_gltf(data / "scene.gltf", &s);
  s.commit();
  EXPECT_EQ(g.meshes, 3);
  ASSERT_TRUE(g.camera);
  // camera.json: (0,-600,150) looking at (0,0,-70), fov_y 40 deg.
  EXPECT_NEAR(g.camera->position.y, -600, 0.01);
  EXPECT_NEAR(g.camera->position.z, 150, 0.01);
  Vec3 want = normalize(Vec3(0, 0, -70) - Vec3(0, -600, 150));
  EXPECT_GT(dot(g.camera->forward, want), 0.9999);
  EXPECT_NEAR(g.camera->yfov, 40 * kPi / 180, 1e-6);
  // The diffuse sphere (r 40 at (-80, 0, -60)): a ray down through its centre meets its top.
  auto h = s.intersect(Ray{Vec3(-80, 0, 100), Vec3(0, 0, -1)});
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->p.z, -20, 0.5);
  EXPECT_EQ(Bsdf(*h->material, h->p, h->ns, h->ng).kind(), Bsdf::Kind::Lambertian);
  h = s.intersect(Ray{Vec3(80, 0, 100), Vec3(0, 0, -1)});
  ASSERT_TRUE(h);
  EXPECT_EQ(Bsdf(*h->material, h->p, h->ns, h->ng).kind(), Bsdf::Kind::Mirror);
}

// A glTF "real" scene written here: an emissive quad (emissiveFactor x KHR_materials_emissive_strength)
// under a translated, rotated node, in metres and Y-up. It lands where the axis conversion puts it,
// emits on its front side only, and simulate turns it into a capture whose truth.json lists it.
std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = bytes[i] << 16 | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0) | (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += tbl[(v >> 18) & 63];
    out += tbl[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? tbl[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? tbl[v & 63] : '=';
  }
  return out;
}

void write_lamp_gltf(const fs::path& path) {
  // A 0.1 m square in the node's XZ plane with normal +Y (local), i.e. facing down once the node is
  // rotated by 180 deg about X; the node sits 0.5 m up (glTF +Y) and 0.1 m towards glTF -Z (world +Y).
  std::vector<float> pos{-0.05f, 0, -0.05f, 0.05f, 0, -0.05f, 0.05f, 0, 0.05f, -0.05f, 0, 0.05f};
  std::vector<uint16_t> idx{0, 2, 1, 0, 3, 2};  // counter-clockwise seen from local +Y: normal +Y
  std::vector<uint8_t> buf(pos.size() * 4 + idx.size() * 2);
  std::memcpy(buf.data(), pos.data(), pos.size() * 4);
  std::memcpy(buf.data() + pos.size() * 4, idx.data(), idx.size() * 2);
  nlohmann::json g = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_materials_emissive_strength"}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0, 1}}}}},
      {"nodes",
       {{{"name", "lamp"}, {"mesh", 0}, {"translation", {0.0, 0.5, -0.1}}, {"rotation", {1.0, 0.0, 0.0, 0.0}}},
        {{"name", "cam"}, {"camera", 0}, {"translation", {0.0, 0.0, 1.0}}}}},
      {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.01}, {"aspectRatio", 2.0}}}}}},
      {"materials",
       {{{"name", "emit"},
         {"emissiveFactor", {1.0, 0.5, 0.25}},
         {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 200.0}}}}},
         {"pbrMetallicRoughness", {{"baseColorFactor", {0.02, 0.02, 0.02, 1.0}}, {"metallicFactor", 0.0}}}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"material", 0}}}}}}},
      {"buffers", {{{"byteLength", buf.size()}, {"uri", "data:application/octet-stream;base64," + base64(buf)}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos.size() * 4}},
        {{"buffer", 0}, {"byteOffset", pos.size() * 4}, {"byteLength", idx.size() * 2}}}},
      {"accessors",
       {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
         {"min", {-0.05, 0, -0.05}}, {"max", {0.05, 0, 0.05}}},
        {{"bufferView", 1}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}}};
  std::ofstream(path) << g.dump();
}

TEST(RenderGltf, EmissiveNodeTransformsAndAxes) {
  testing::TempDir dir;
  write_lamp_gltf(dir / "lamp.gltf");
  Scene s;
  auto g = load_gltf(dir / "lamp.gltf", &s);
  s.commit();
  ASSERT_EQ(s.objects().size(), 1u);
  const auto& lamp = s.objects()[0];
  EXPECT_EQ(lamp.name, "lamp");
  EXPECT_NEAR(lamp.center.x, 0, 1e-6);
  EXPECT_NEAR(lamp.center.y, 100, 1e-4);  // glTF -Z -> world +Y, mm
  EXPECT_NEAR(lamp.center.z, 500, 1e-4);  // glTF +Y -> world +Z
  EXPECT_NEAR(lamp.size.x, 100, 1e-4);
  EXPECT_FLOAT_EQ(lamp.radiance.r, 200.f);
  EXPECT_FLOAT_EQ(lamp.radiance.g, 100.f);
  // Front side faces down: seen from below it glows, from above it does not.
  Ray up{Vec3(0, 100, 0), Vec3(0, 0, 1)};
  auto h = s.intersect(up);
  ASSERT_TRUE(h);
  EXPECT_FLOAT_EQ(Scene::emitted(*h, up.d).r, 200.f);
  Ray down{Vec3(0, 100, 1000), Vec3(0, 0, -1)};
  h = s.intersect(down);
  ASSERT_TRUE(h);
  EXPECT_TRUE(Scene::emitted(*h, down.d).is_black());
  ASSERT_TRUE(g.camera);
  EXPECT_NEAR(g.camera->position.y, -1000, 1e-6);  // glTF +Z -> world -Y
  EXPECT_NEAR(g.camera->forward.y, 1, 1e-9);       // glTF cameras look down their -Z
  EXPECT_NEAR(g.camera->up.z, 1, 1e-9);
  EXPECT_DOUBLE_EQ(g.camera->aspect, 2.0);

  auto r = testing::run_cli({"simulate", (dir / "lamp.gltf").string(), "--grid", "2x2", "--stage", "-100,100,-100,100",
                             "--height", "0", "--size", "32x16", "--spp", "4", "--heldout", "1", "--whiteboard",
                             "--whiteboard-size", "8", "--whiteboard-spp", "4", "-o", (dir / "cap").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir / "cap" / "truth.json");
  auto truth = nlohmann::json::parse(in);
  ASSERT_EQ(truth["lights"].size(), 1u);
  EXPECT_EQ(truth["lights"][0]["type"], "mesh");
  // The board under the lamp: irradiance of a 100 mm square 500 mm up, about L A / d^2.
  Image wb = read_image(dir / "cap" / "whiteboard.exr");
  double E_approx = 200.0 * 100 * 100 / (500.0 * 500 + 100.0 * 100);
  double centre = (wb.at(3, 3).r + wb.at(4, 3).r + wb.at(3, 4).r + wb.at(4, 4).r) / 4 * kPi / 0.8;
  EXPECT_NEAR(centre / E_approx, 1.0, 0.15);
  EXPECT_TRUE(fs::exists(dir / "cap" / "heldout" / "h000.exr"));
}

// A base-colour texture (sRGB PNG) on a quad with TEXCOORD_0: the albedo follows the texture, decoded
// to linear, times the base-colour factor.
TEST(RenderGltf, BaseColourTexture) {
  testing::TempDir dir;
  Image tex(2, 1);
  tex.at(0, 0) = Rgb(0.8f, 0.1f, 0.1f);
  tex.at(1, 0) = Rgb(0.1f, 0.1f, 0.8f);
  write_png(dir / "tex.png", tex, 0.0);
  // Quad in glTF's XZ plane (world XY at z = 0), u along x.
  std::vector<float> pos{-0.1f, 0, 0.1f, 0.1f, 0, 0.1f, 0.1f, 0, -0.1f, -0.1f, 0, -0.1f};
  std::vector<float> uv{0, 0, 1, 0, 1, 1, 0, 1};
  std::vector<uint16_t> idx{0, 1, 2, 0, 2, 3};
  std::vector<uint8_t> buf(pos.size() * 4 + uv.size() * 4 + idx.size() * 2);
  std::memcpy(buf.data(), pos.data(), pos.size() * 4);
  std::memcpy(buf.data() + pos.size() * 4, uv.data(), uv.size() * 4);
  std::memcpy(buf.data() + pos.size() * 4 + uv.size() * 4, idx.data(), idx.size() * 2);
  const size_t o_uv = pos.size() * 4, o_idx = o_uv + uv.size() * 4;
  nlohmann::json g = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"name", "quad"}, {"mesh", 0}}}},
      {"images", {{{"uri", "tex.png"}}}},
      {"samplers", {{{"magFilter", 9728}}}},
      {"textures", {{{"source", 0}, {"sampler", 0}}}},
      {"materials",
       {{{"name", "tex"},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", {0.5, 1.0, 1.0, 1.0}}, {"metallicFactor", 0.0}, {"baseColorTexture", {{"index", 0}}}}}}}},
      {"meshes",
       {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"indices", 2}, {"material", 0}}}}}}},
      {"buffers", {{{"byteLength", buf.size()}, {"uri", "data:application/octet-stream;base64," + base64(buf)}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", o_uv}},
        {{"buffer", 0}, {"byteOffset", o_uv}, {"byteLength", uv.size() * 4}},
        {{"buffer", 0}, {"byteOffset", o_idx}, {"byteLength", idx.size() * 2}}}},
      {"accessors",
       {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
         {"min", {-0.1, 0, -0.1}}, {"max", {0.1, 0, 0.1}}},
        {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
        {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}}};
  std::ofstream(dir / "quad.gltf") << g.dump();
  Scene s;
  load_gltf(dir / "quad.gltf", &s);
  s.commit();
  for (double x : {-50.0, 50.0}) {  // texel centres (u = 1/4, 3/4): bilinear lookups return the texel
    auto h = s.intersect(Ray{Vec3(x, 0, 100), Vec3(0, 0, -1)});
    ASSERT_TRUE(h);
    Rgb a = h->material->albedo(h->p, h->uv);
    Rgb want = x < 0 ? Rgb(0.4f, 0.1f, 0.1f) : Rgb(0.05f, 0.1f, 0.8f);  // factor (0.5, 1, 1) x texel
    EXPECT_NEAR(a.r, want.r, 0.01) << x;
    EXPECT_NEAR(a.g, want.g, 0.01) << x;
    EXPECT_NEAR(a.b, want.b, 0.01) << x;
  }
}

// On two_lights/relight the single probe ignores where the lights are and over-brightens, while the
// uniform light field comes closer to Blender's truth (through the CLI, at 80x60).
TEST(RenderRelight, UniformCloserThanSingleOnTwoLights) {
  PF_REQUIRE_DATA(data, "two_lights");
  testing::TempDir dir;
  Image truth = read_image(data / "relight" / "truth.exr");
  // Box-downsample the 320x240 truth to 80x60.
  Image small(80, 60);
  for (int r = 0; r < truth.height; ++r)
    for (int c = 0; c < truth.width; ++c) small.at(c / 4, r / 4) += truth.at(c, r) * (1.f / 16);
  std::map<std::string, double> ratio;
  for (std::string f : {"single", "uniform"}) {
    auto out = dir / (f + ".exr");
    auto res = testing::run_cli({"render", (data / "relight" / "scene.gltf").string(), "--light",
                                 (data / "manifest.json").string(), "--field", f, "--spp", "16", "--size", "80x60",
                                 "--no-caustics", "-o", out.string()});
    ASSERT_EQ(res.exit_code, 0) << res.err;
    ASSERT_TRUE(fs::exists(preview_path(out)));
    ratio[f] = mean_luminance(read_image(out)) / mean_luminance(small);
  }
  EXPECT_GT(ratio["single"], 1.3) << "single-probe lighting should be visibly too bright here";
  EXPECT_LT(std::abs(ratio["uniform"] - 1), std::abs(ratio["single"] - 1));
  EXPECT_NEAR(ratio["uniform"], 1.0, 0.25);
}

TEST(RenderCli, SimulateAndRenderRefuseBadInput) {
  testing::TempDir dir;
  auto r = testing::run_cli({"simulate", "builtin:two_lights", "--grid", "3x3", "--positions", "x.json", "--stage",
                             "-1,1,-1,1", "--height", "0", "--size", "16x8", "-o", (dir / "a").string()});
  EXPECT_EQ(r.exit_code, 1);
  r = testing::run_cli({"simulate", "builtin:two_lights", "--grid", "3x3", "--stage", "1,-1,-1,1", "--height", "0",
                        "--size", "16x8", "-o", (dir / "b").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "b" / "manifest.json"));
  std::ofstream(dir / "bad.gltf") << "{ not json";
  r = testing::run_cli({"simulate", (dir / "bad.gltf").string(), "--grid", "2x2", "--stage", "-1,1,-1,1", "--height",
                        "0", "--size", "16x8", "-o", (dir / "c").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.gltf"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "c" / "manifest.json"));
}

// A positions file instead of a grid: the probes keep their ids and positions.
TEST(RenderCli, SimulateFromPositionsFile) {
  testing::TempDir dir;
  std::ofstream(dir / "pos.json") << R"({"units":"cm","probes":[{"id":"a","position":[1,2,0]},)"
                                  << R"({"id":"b","position":[-3,0,0]}]})";
  auto r = testing::run_cli({"simulate", "builtin:two_lights", "--positions", (dir / "pos.json").string(), "--stage",
                             "-100,100,-100,100", "--height", "0", "--size", "16x8", "--spp", "2", "-o",
                             (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Manifest m = load_manifest(dir / "out" / "manifest.json");
  ASSERT_EQ(m.probes.size(), 2u);
  EXPECT_EQ(m.probes[0].id, "a");
  EXPECT_EQ(m.probes[0].position, Vec3(10, 20, 0));  // cm -> mm
  EXPECT_TRUE(fs::exists(dir / "out" / "probes" / "b.exr"));
}

// --shared-noise reproduces what one-seed renderers (Blender Cycles' default) do: every probe draws the
// same per-pixel random numbers, so two probes a millimetre apart carry the same noise pattern, while
// by default their noise is independent (docs/indirect.md explains why it matters for evaluation).
TEST(RenderCli, SharedNoiseRepeatsThePixelNoiseAcrossProbes) {
  testing::TempDir dir;
  std::ofstream(dir / "pos.json") << R"({"units":"mm","probes":[{"id":"a","position":[0,0,0]},)"
                                  << R"({"id":"b","position":[1,0,0]}]})";
  auto difference = [&](bool shared) {
    std::string out = (dir / (shared ? "shared" : "independent")).string();
    std::vector<std::string> args = {"simulate", "builtin:two_lights", "--positions", (dir / "pos.json").string(),
                                     "--stage", "-100,100,-100,100", "--height", "0", "--size", "32x16", "--spp", "2",
                                     "-o", out};
    if (shared) args.push_back("--shared-noise");
    auto r = testing::run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    Image a = read_image(fs::path(out) / "probes" / "a.exr"), b = read_image(fs::path(out) / "probes" / "b.exr");
    double num = 0, den = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
      num += std::abs(luminance(a.pixels[i]) - luminance(b.pixels[i]));
      den += luminance(a.pixels[i]) + luminance(b.pixels[i]);
    }
    return 2 * num / den;
  };
  double independent = difference(false), shared = difference(true);
  EXPECT_GT(independent, 0.1);  // 2 spp: large per-pixel noise
  EXPECT_LT(shared, 0.25 * independent);
}

// The pfield fuzz target's mesh with coordinates near 1e-37 (core/embree_float.h) as a scene: the
// render scene hands Embree its vertices the same way and aborted the same way before.
TEST(RenderScene, VerticesNearTheSmallestFloatCommit) {
  const auto file = std::filesystem::path(PROBEFIELD_SOURCE_DIR) / "src/indirect/testdata/subnormal_vertices.pfield";
  std::ifstream in(file, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  PfieldReader rd(std::move(bytes), file.string());
  const IndirectLight light = IndirectLight::deserialise(rd.chunk(fourcc("INDR")), file.string());
  Scene scene;
  Mesh m;
  m.positions = light.mesh().vertices;
  m.triangles = light.mesh().triangles;
  m.material = scene.add_material(Material::lambertian(Rgb(0.5f)));
  scene.add_mesh(std::move(m));
  scene.commit();
  // The fuzzer's mesh is no closed surface; what counts is that the build and a query return.
  scene.intersect(Ray{Vec3(50, 50, 0), Vec3(0, 0, 1)});
  EXPECT_EQ(scene.meshes().size(), 1u);
}

}  // namespace
}  // namespace pf::render
