// Tests of the built-in scene registry: every scene builds, its truth (Scene::objects(), which
// truth.json is written from) is checked against the geometry by tracing rays, the issues' scenes
// have the parameters their descriptions give, simulate fills in a scene's layout, and --relight
// writes a folder that loads and renders back.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "io/manifest.h"
#include "io/image_io.h"
#include "render/gltf_scene.h"
#include "render/integrator.h"
#include "render/preview.h"
#include "render/relight_layout.h"
#include "render/scene_registry.h"
#include "render/scenes.h"
#include "testing/testing.h"

namespace pf::render {
namespace {

namespace fs = std::filesystem;

double mean(const Rgb& c) { return (c.r + c.g + c.b) / 3.0; }

// The first hit along o + t d, if any, and whether it is on an emitter radiating `L` towards o.
struct Probe {
  bool hit = false, lit = false;
  double t = 0;
  Vec3 p;
};
Probe shoot(const Scene& s, const Vec3& o, const Vec3& d, const Rgb& L) {
  Ray r{o, normalize(d)};
  auto h = s.intersect(r);
  Probe out;
  if (!h) return out;
  out.hit = true, out.t = h->t, out.p = h->p;
  out.lit = Scene::emitted(*h, r.d) == L;
  return out;
}

// A rect light as truth.json states it: rays from 2 mm in front (other objects may be near: the
// demo's plate is 5 mm under a lamp) hit it inside its stated extent (at 45% of each half-size) and
// miss it beyond (at 55%), at distance 2; from just behind they hit it and a one-sided light sends
// nothing that way.
void expect_rect_matches_geometry(const Scene& s, const ObjectInfo& o) {
  SCOPED_TRACE(o.name);
  const Vec3 n = o.normal, u = o.u_axis, v = cross(n, u);
  EXPECT_NEAR(length(n), 1.0, 1e-9);
  EXPECT_NEAR(dot(n, u), 0.0, 1e-9);
  for (double su : {-1.0, 1.0})
    for (double sv : {-1.0, 1.0}) {
      const Vec3 in = o.center + u * (0.45 * su * o.size.x) + v * (0.45 * sv * o.size.y);
      Probe p = shoot(s, in + n * 2, -n, o.radiance);
      EXPECT_TRUE(p.lit) << "inside corner " << su << "," << sv;
      EXPECT_NEAR(p.t, 2, 1e-3);
      const Vec3 out = o.center + u * (0.55 * su * o.size.x) + v * (0.55 * sv * o.size.y);
      EXPECT_FALSE(shoot(s, out + n * 2, -n, o.radiance).lit) << "outside corner " << su << "," << sv;
    }
  Probe back = shoot(s, o.center - n * 0.5, n, o.radiance);
  EXPECT_TRUE(back.hit);
  EXPECT_NEAR(back.t, 0.5, 1e-3);
  EXPECT_EQ(back.lit, !o.one_sided) << "seen from behind";
}

void expect_sphere_matches_geometry(const Scene& s, const ObjectInfo& o) {
  SCOPED_TRACE(o.name);
  for (const Vec3& d : {Vec3(0, 0, -1), Vec3(1, 0, 0), Vec3(0, -1, 0.3)}) {
    const Vec3 dir = normalize(d);
    Probe p = shoot(s, o.center - dir * (o.radius + 20), dir, o.radiance);
    EXPECT_TRUE(p.lit);
    EXPECT_NEAR(p.t, 20, 0.02 * o.radius);  // tessellation: within 2% of the radius
  }
}

// Occluders (meshes, boxes): a ray towards the centre of the stated box meets the object inside it.
void expect_occluder_matches_geometry(const Scene& s, const ObjectInfo& o) {
  SCOPED_TRACE(o.name);
  const Vec3 lo = o.center - o.size * 0.5 - Vec3(1, 1, 1), hi = o.center + o.size * 0.5 + Vec3(1, 1, 1);
  int inside = 0;
  for (const Vec3& d : {Vec3(0, 0, -1), Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 1)}) {
    Probe p = shoot(s, o.center - normalize(d) * 40, d, Rgb(-1.f));
    if (p.hit && p.t <= 40 + 1e-6 && p.p.x >= lo.x && p.p.y >= lo.y && p.p.z >= lo.z && p.p.x <= hi.x &&
        p.p.y <= hi.y && p.p.z <= hi.z)
      ++inside;
  }
  EXPECT_GE(inside, 1);
}

TEST(SceneRegistry, NamesAreUniqueAndUnknownNamesRefused) {
  std::set<std::string> names;
  for (const auto& s : builtin_scenes()) {
    EXPECT_TRUE(names.insert(s.name).second) << s.name;
    EXPECT_EQ(find_builtin_scene(s.name), &s);
    EXPECT_FALSE(s.summary.empty());
  }
  for (const char* n : {"two_lights", "demo", "plates", "foliage", "window_room", "wall_lamp", "ceiling_panels",
                        "outside_lights", "slanted_panel", "foliage_point", "hard_plate", "bare_area", "slanted_pole"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_EQ(find_builtin_scene("nope"), nullptr);
  try {
    builtin_scene_from_source("builtin:nope");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("builtin:nope"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("window_room"), std::string::npos);
  }
}

TEST(SceneRegistry, EverySceneBuildsAndItsTruthMatchesItsGeometry) {
  for (const auto& b : builtin_scenes()) {
    SCOPED_TRACE(b.name);
    Scene s;
    b.build(&s);
    s.commit();
    ASSERT_TRUE(s.has_emitters());
    int lights = 0;
    for (const auto& o : s.objects()) {
      if (o.emissive) {
        ++lights;
        EXPECT_GT(mean(o.radiance), 0);
        if (o.type == "rect") expect_rect_matches_geometry(s, o);
        else if (o.type == "sphere") expect_sphere_matches_geometry(s, o);
        else ADD_FAILURE() << o.name << ": a built-in light of type " << o.type;
      } else if (o.occluder) {
        expect_occluder_matches_geometry(s, o);
      }
    }
    EXPECT_GE(lights, 1);
    // The table under the stage is where the registry says (the relight ground rests on it).
    Probe down = shoot(s, Vec3(0.5 * (b.layout.x0 + b.layout.x1) + 1, 0.5 * (b.layout.y0 + b.layout.y1) + 1,
                                b.layout.height), Vec3(0, 0, -1), Rgb(-1.f));
    ASSERT_TRUE(down.hit);
    EXPECT_NEAR(down.p.z, b.floor_z, 1e-6);
    // The room is closed: rays in the 26 axis and diagonal directions from the stage centre all hit.
    for (int i = 0; i < 27; ++i) {
      Vec3 d(i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1);
      if (length(d) > 0) {
        EXPECT_TRUE(shoot(s, Vec3(1, 2, 3), d, Rgb(-1.f)).hit) << d.x << d.y << d.z;
      }
    }
  }
}

std::vector<ObjectInfo> lights_of(const std::string& name) {
  Scene s;
  find_builtin_scene(name)->build(&s);
  std::vector<ObjectInfo> out;
  for (const auto& o : s.objects())
    if (o.emissive) out.push_back(o);
  return out;
}

// The parameters issue 11 gives for its window room.
TEST(SceneRegistry, WindowRoomIsIssue11sRoom) {
  const auto lights = lights_of("window_room");
  ASSERT_EQ(lights.size(), 3u);
  int panels = 0;
  for (const auto& l : lights) {
    EXPECT_TRUE(l.one_sided) << l.name;
    if (l.normal == Vec3(0, 0, -1)) {
      ++panels;
      EXPECT_EQ(l.size, Vec3(400, 400, 0));
      EXPECT_EQ(l.center.z, 1400);
      EXPECT_GE(mean(l.radiance), 35);
      EXPECT_LE(mean(l.radiance), 40);
    } else {
      EXPECT_NEAR(l.normal.y, -1, 1e-12) << "the window faces into the room from the +Y wall";
      const Vec3 v = cross(l.normal, l.u_axis);
      const bool u_vertical = std::abs(l.u_axis.z) > 1 - 1e-9;
      EXPECT_TRUE(u_vertical || std::abs(v.z) > 1 - 1e-9) << "one edge vertical";
      EXPECT_EQ(u_vertical ? l.size.x : l.size.y, 600) << "600 tall";
      EXPECT_EQ(u_vertical ? l.size.y : l.size.x, 800) << "800 wide";
      EXPECT_NEAR(std::hypot(l.center.x, l.center.y), 1500, 2);
      EXPECT_EQ(l.center.z, 600);
      EXPECT_GE(mean(l.radiance), 15);
      EXPECT_LE(mean(l.radiance), 20);
      EXPECT_GT(l.radiance.b, l.radiance.r) << "bluish";
    }
  }
  EXPECT_EQ(panels, 2);
  // Floor 100 mm below the capture plane, ceiling at 2 m, walls 1.5 m from the centre.
  Scene s;
  build_window_room_scene(&s);
  s.commit();
  EXPECT_NEAR(shoot(s, Vec3(0, 0, 0), Vec3(0, 0, 1), Rgb(-1.f)).p.z, 2000, 1e-6);
  EXPECT_NEAR(shoot(s, Vec3(0, 0, 0), Vec3(-1, 0, 0), Rgb(-1.f)).p.x, -1500, 1e-6);
  const auto* b = find_builtin_scene("window_room");
  EXPECT_EQ(b->layout.x1 - b->layout.x0, 500);
  EXPECT_EQ(b->layout.y1 - b->layout.y0, 500);
}

TEST(SceneRegistry, OutsideLightsAreAtTwoHeightsTwoOutsideTheStage) {
  const auto lights = lights_of("outside_lights");
  const auto& l = find_builtin_scene("outside_lights")->layout;
  ASSERT_EQ(lights.size(), 5u);
  int outside = 0, at450 = 0;
  std::vector<Vec3> at700;
  for (const auto& o : lights) {
    EXPECT_EQ(o.size, Vec3(60, 60, 0));
    EXPECT_EQ(o.normal, Vec3(0, 0, -1));
    if (o.center.x < l.x0 || o.center.x > l.x1 || o.center.y < l.y0 || o.center.y > l.y1) ++outside;
    if (o.center.z == 450) ++at450;
    if (o.center.z == 700) at700.push_back(o.center);
  }
  EXPECT_EQ(outside, 2);
  EXPECT_EQ(at450, 3);
  ASSERT_EQ(at700.size(), 2u);
  EXPECT_NEAR(length(at700[0] - at700[1]), 500, 1e-9);
}

TEST(SceneRegistry, WallLampAndSlantedPanelFaceTheStage) {
  const auto lamp = lights_of("wall_lamp");
  ASSERT_EQ(lamp.size(), 1u);
  EXPECT_LT(lamp[0].center.x, -1300) << "on the -X wall";
  EXPECT_NEAR(dot(lamp[0].normal, normalize(-lamp[0].center)), 1, 1e-9);
  const auto panel = lights_of("slanted_panel");
  ASSERT_EQ(panel.size(), 1u);
  EXPECT_NEAR(std::acos(-panel[0].normal.z) * 180 / kPi, 45, 1e-9);
  EXPECT_GT(dot(panel[0].normal, -panel[0].center), 0);
  for (const auto& p : lights_of("ceiling_panels")) {
    EXPECT_GE(std::min(p.size.x, p.size.y), 300);
    EXPECT_LE(std::max(p.size.x, p.size.y), 600);
  }
}

// Issue 12's bonsai: one 5 mm sphere at 650 mm, 34 dark leaves at 285-315 mm (semi-axes 10-25 mm,
// tilts up to 25 degrees) that shadow the stage, and a trunk standing on the table outside the stage.
TEST(SceneRegistry, FoliagePointIsIssue12sBonsai) {
  Scene s;
  build_foliage_point_scene(&s);
  s.commit();
  const auto lights = lights_of("foliage_point");
  ASSERT_EQ(lights.size(), 1u);
  EXPECT_EQ(lights[0].type, "sphere");
  EXPECT_EQ(lights[0].radius, 5);
  EXPECT_EQ(lights[0].center, Vec3(0, 0, 650));
  int leaves = 0;
  for (const auto& o : s.objects()) {
    if (o.name.rfind("leaf_", 0) != 0) continue;
    ++leaves;
    EXPECT_TRUE(o.occluder);
    EXPECT_GE(o.center.z - o.size.z / 2, 285 - 25 * std::sin(25 * kPi / 180) - 1e-9) << o.name;
    EXPECT_LE(o.center.z + o.size.z / 2, 315 + 25 * std::sin(25 * kPi / 180) + 1e-9) << o.name;
    EXPECT_LE(std::max(o.size.x, o.size.y), 50 + 1e-9) << o.name;
    EXPECT_GE(std::max(o.size.x, o.size.y), 20 - 1e-9) << o.name;
  }
  EXPECT_EQ(leaves, 34);
  // Shadow rays from the stage to the light: some blocked, some not (dappled, not covered).
  int blocked = 0, n = 0;
  for (int i = 0; i < 21; ++i)
    for (int j = 0; j < 21; ++j, ++n)
      blocked += s.occluded(Vec3(-250 + 25 * i, -250 + 25 * j, 0), Vec3(0, 0, 645)) ? 1 : 0;
  EXPECT_GT(blocked, n / 10);
  EXPECT_LT(blocked, n * 9 / 10);
  for (const auto& o : s.objects())
    if (o.name == "trunk") {
      EXPECT_LT(o.center.z - o.size.z / 2, -90) << "standing on the table";
    }
}

TEST(SceneRegistry, HardPlateAndPoleShadowTheStage) {
  for (const char* name : {"hard_plate", "slanted_pole"}) {
    SCOPED_TRACE(name);
    Scene s;
    find_builtin_scene(name)->build(&s);
    s.commit();
    ASSERT_EQ(lights_of(name).size(), 1u);
    const Vec3 L = lights_of(name)[0].center + Vec3(0, 0, -1);
    int blocked = 0, n = 0;
    for (int i = 0; i < 21; ++i)
      for (int j = 0; j < 21; ++j, ++n) blocked += s.occluded(Vec3(-250 + 25 * i, -250 + 25 * j, 0), L) ? 1 : 0;
    EXPECT_GT(blocked, n / 50) << "a shadow on the stage";
    EXPECT_LT(blocked, n / 2) << "not the whole stage";
  }
}

}  // namespace
}  // namespace pf::render

namespace pf::render {
namespace {

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(std::ifstream(p)); }

// simulate with no layout options takes the scene's own stage, height and grid, and writes its
// lights, room and table into truth.json.
TEST(SceneRegistryCli, SimulateUsesTheScenesLayoutAndTruth) {
  testing::TempDir tmp;
  for (const char* name : {"window_room", "foliage_point"}) {
    SCOPED_TRACE(name);
    const BuiltinScene& b = *find_builtin_scene(name);
    const fs::path dir = tmp / name;
    auto r = testing::run_cli({"-q", "simulate", std::string("builtin:") + name, "--grid", "2x2", "--size", "16x8",
                               "--spp", "2", "-o", dir.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto truth = read_json(dir / "truth.json");
    EXPECT_EQ(truth["stage"], nlohmann::json::array({b.layout.x0, b.layout.x1, b.layout.y0, b.layout.y1}));
    EXPECT_EQ(truth["capture_plane_z"], b.layout.height);
    EXPECT_EQ(truth["floor_z"], b.floor_z);
    EXPECT_EQ(truth["room"], b.room);
    Scene s;
    b.build(&s);
    nlohmann::json lights = nlohmann::json::array(), occluders = nlohmann::json::array();
    for (const auto& o : s.objects()) {
      if (o.emissive) lights.push_back(o.to_json());
      else if (o.occluder) occluders.push_back(o.to_json());
    }
    EXPECT_EQ(truth["lights"], lights);
    EXPECT_EQ(truth["occluders"], occluders);
    EXPECT_EQ(load_manifest(dir / "manifest.json").probes.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      Image img = read_image(dir / "probes" / fmt::format("p{:03d}.exr", i));
      EXPECT_EQ(img.width, 16);
      double sum = 0;
      for (const auto& p : img.pixels) sum += luminance(p);
      EXPECT_GT(sum, 0);
    }
  }
  auto r = testing::run_cli({"simulate", "--list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const auto& b : builtin_scenes()) EXPECT_NE(r.out.find("builtin:" + b.name), std::string::npos) << b.name;
  r = testing::run_cli({"simulate", "builtin:nope", "-o", (tmp / "x").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("builtin:nope"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "x" / "manifest.json"));
}

// The relight glTF holds exactly the virtual objects the truth render inserted: same vertices (to
// float precision in metres), materials and camera rays.
TEST(SceneRegistryRelight, GltfHoldsTheInsertedObjectsAndCamera) {
  testing::TempDir tmp;
  const RelightLayout l = RelightLayout::around(30, -20, 50);
  write_relight_gltf(tmp / "scene.gltf", l, 4.0 / 3.0);
  ASSERT_TRUE(fs::exists(tmp / "scene.bin"));
  Scene loaded, made;
  GltfScene g = load_gltf(tmp / "scene.gltf", &loaded);
  add_relight_objects(&made, l, true);
  ASSERT_EQ(g.meshes, 3);
  ASSERT_EQ(loaded.meshes().size(), made.meshes().size());
  for (size_t i = 0; i < made.meshes().size(); ++i) {
    const Mesh &a = loaded.meshes()[i], &b = made.meshes()[i];
    ASSERT_EQ(a.positions.size(), b.positions.size());
    ASSERT_EQ(a.triangles, b.triangles);
    double worst = 0;
    for (size_t k = 0; k < a.positions.size(); ++k) worst = std::max(worst, length(a.positions[k] - b.positions[k]));
    EXPECT_LT(worst, 1e-4) << "mesh " << i << " (mm)";
    const Material &ma = loaded.materials()[a.material], &mb = made.materials()[b.material];
    EXPECT_EQ(ma.base_colour, mb.base_colour) << i;
    EXPECT_EQ(ma.metallic >= 0.5, mb.metallic >= 0.5) << i;
    EXPECT_EQ(ma.roughness, mb.roughness) << i;
  }
  ASSERT_TRUE(g.camera);
  EXPECT_NEAR(g.camera->aspect, 4.0 / 3.0, 1e-6);
  const PerspectiveCamera ca = g.camera->make(64, 48), cb = l.camera(64, 48);
  for (const Vec2& px : {Vec2(0, 0), Vec2(64, 0), Vec2(32, 24), Vec2(0, 48), Vec2(64, 48)}) {
    Ray ra = ca.generate(px.x, px.y), rb = cb.generate(px.x, px.y);
    EXPECT_LT(length(ra.o - rb.o), 1e-3);
    EXPECT_LT(length(ra.d - rb.d), 1e-6) << px.x << "," << px.y;
  }
}

// simulate --relight at tiny size: the folder loads, camera.json agrees with the glTF, and
// `probefield render` of it lit by the capture's uniform field comes close to the truth render.
// Measured: mean ratio 0.974, 4x4-binned rel RMSE 0.30 (the truth shifted by 6 px: 0.46; probes of
// 32x16 instead of 64x32 make the field itself 1.44x too bright, so the capture is kept at 64x32).
TEST(SceneRegistryRelight, SimulateRelightWritesAFolderThatRendersBack) {
  testing::TempDir tmp;
  const fs::path dir = tmp / "cap";
  auto r = testing::run_cli({"-q", "simulate", "builtin:two_lights", "--grid", "3x3", "--size", "64x32", "--spp", "8",
                             "--relight", "--relight-size", "48x36", "--relight-spp", "16", "-o", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"scene.gltf", "scene.bin", "camera.json", "truth.exr"})
    EXPECT_TRUE(fs::exists(dir / "relight" / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "relight.partial"));
  const auto cam = read_json(dir / "relight" / "camera.json");
  EXPECT_EQ(cam["width"], 48);
  EXPECT_EQ(cam["position"], nlohmann::json::array({0.0, -600.0, 150.0}));
  EXPECT_EQ(cam["look_at"], nlohmann::json::array({0.0, 0.0, -70.0}));
  const auto truth = read_json(dir / "truth.json");
  EXPECT_EQ(truth["relight"]["samples"], 16);
  EXPECT_EQ(truth["relight"]["ground"]["center"], nlohmann::json::array({0.0, 0.0, -100.0}));
  Image t = read_image(dir / "relight" / "truth.exr");
  ASSERT_EQ(t.width, 48);
  ASSERT_EQ(t.height, 36);

  auto rr = testing::run_cli({"-q", "render", (dir / "relight" / "scene.gltf").string(), "--light",
                              (dir / "manifest.json").string(), "--field", "uniform", "--spp", "16", "--no-caustics",
                              "--size", "48x36", "--compare", (dir / "relight" / "truth.exr").string(), "-o",
                              (tmp / "back.exr").string()});
  ASSERT_EQ(rr.exit_code, 0) << rr.err;
  const auto res = nlohmann::json::parse(rr.out);
  EXPECT_NEAR(res["mean_ratio"].get<double>(), 1.0, 0.1) << rr.out;
  Image back = read_image(tmp / "back.exr");
  auto binned = [](const Image& img) {
    Image out(img.width / 4, img.height / 4);
    for (int y = 0; y < out.height * 4; ++y)
      for (int x = 0; x < out.width * 4; ++x) out.at(x / 4, y / 4) += img.at(x, y) * (1.f / 16);
    return out;
  };
  EXPECT_LT(relative_rmse(binned(back), binned(t)), 0.4);
}

// The relight layout is the data set's: the same objects and camera (truth.json's relight section and
// camera.json, field by field), and simulate --relight of builtin:two_lights renders what Blender
// rendered in two_lights/relight (box-downsampled 4x to 80x60). Measured at 80x60 and 32 spp: mean
// ratio 1.028, 4x4-binned rel RMSE 0.108; at 320x240 and 256 spp: 1.020 and 0.121 (Blender: 512 spp;
// the rest is noise and the walls' checkers, which the mirror sphere shows and which are not
// Blender's exactly). The image comparison catches a missing object or a wrong camera, not a 20 mm
// shift (0.133): the fields above do that.
TEST(SceneRegistryRelight, TwoLightsRelightTruthMatchesBlender) {
  PF_REQUIRE_DATA(data, "two_lights");
  testing::TempDir tmp;
  auto r = testing::run_cli({"-q", "simulate", "builtin:two_lights", "--grid", "1x1", "--size", "4x2", "--spp", "1",
                             "--relight", "--relight-size", "80x60", "--relight-spp", "32", "-o", (tmp / "c").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ours_truth = read_json(tmp / "c" / "truth.json")["relight"], theirs = read_json(data / "truth.json")["relight"];
  for (const char* obj : {"diffuse_sphere", "mirror_sphere", "ground"})
    for (const auto& [key, value] : theirs[obj].items())
      if (key != "note") {
        EXPECT_EQ(ours_truth[obj][key], value) << obj << "." << key;
      }
  const auto cam = read_json(tmp / "c" / "relight" / "camera.json"), cam_d = read_json(data / "relight" / "camera.json");
  for (const char* key : {"units", "projection", "position", "look_at", "up", "fov_y_deg", "image"})
    EXPECT_EQ(cam[key], cam_d[key]) << key;
  auto box = [](const Image& img, int k) {
    Image out(img.width / k, img.height / k);
    for (int y = 0; y < out.height * k; ++y)
      for (int x = 0; x < out.width * k; ++x)
        out.at(x / k, y / k) += Rgb(std::max(0.f, img.at(x, y).r), std::max(0.f, img.at(x, y).g),
                                    std::max(0.f, img.at(x, y).b)) * (1.f / float(k * k));
    return out;
  };
  const Image ours = read_image(tmp / "c" / "relight" / "truth.exr");
  const Image blender = box(read_image(data / "relight" / "truth.exr"), 4);
  ASSERT_EQ(ours.width, blender.width);
  EXPECT_NEAR(mean_luminance(ours) / mean_luminance(blender), 1.0, 0.06);
  EXPECT_LT(relative_rmse(box(ours, 4), box(blender, 4)), 0.2);
}

}  // namespace
}  // namespace pf::render
