// Issue 12's occluder layers on a path-traced capture of builtin:foliage_point (34 dark leaves at
// 285-315 mm under a 5 mm sphere at 650 mm), 7x7 probes at 83 mm over the stage, 256x128, 2 spp, one
// bounce (the ceiling behind the leaves is lit): the shadows on a ground plane 100 mm below the
// capture plane against the scene's own ray tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "capture/capture.h"
#include "direct/direct_builder.h"
#include "eval/metrics.h"
#include "eval/stage_irradiance.h"
#include "io/image_io.h"
#include "eval/probe_prediction.h"
#include "field/field_builder.h"
#include "field/nonuniform_field.h"
#include "field/probe_fields.h"
#include "io/pfield.h"
#include "export/blender_rig.h"
#include "export/emitter_fit.h"
#include "view/scene_document.h"
#include <fstream>
#include <functional>
#include "occluders/occluder_builder.h"
#include "occluders/occluder_mesh.h"
#include "render/scene.h"
#include "render/scene_registry.h"
#include "render/simulate.h"
#include "segment/fill.h"
#include "testing/testing.h"

namespace pf {
namespace {
using namespace pf::render;
namespace fs = std::filesystem;

// The light of builtin:foliage_point (scenes_shadows.cpp).
const Vec3 kLightCentre(0, 0, 650);
constexpr double kSpacing = 500.0 / 6, kGround = -100;

// Builds the built-in scene `name` into *scene and returns the folder of its capture, simulated with
// `o` once for every test process of this binary (ctest runs each test in its own).
fs::path shared_capture(const char* name, const std::string& folder, Scene* scene, SimulateOptions o) {
  find_builtin_scene(name)->build(scene);
  scene->commit();
  return testing::shared_test_folder(folder, [&](const fs::path& out) {
    o.out_dir = out;
    simulate_capture(*scene, o);
  });
}

// The file rd reads, written to `to` with chunk `id`'s payload replaced by `payload`.
void copy_with_chunk(const PfieldReader& rd, const std::string& id, const std::vector<uint8_t>& payload,
                     const fs::path& to) {
  PfieldWriter w;
  for (const auto& [name, n] : rd.chunk_sizes()) {
    const FourCC cc{name[0], name[1], name[2], name[3]};
    auto c = rd.chunk(cc);
    w.add_chunk(cc, name == id ? payload : std::vector<uint8_t>(c.begin(), c.end()));
  }
  w.write(to);
}

DirectBuildResult quiet_direct(const Capture& cap) {
  DirectBuildOptions d;
  d.progress = false;
  return build_direct(cap, d);
}

struct Fixture {
  std::filesystem::path dir;  // the outputs' folder (removed at exit)
  Scene scene;
  std::shared_ptr<Capture> cap;
  Capture held;
  DirectBuildResult direct;
  OccluderBuildResult occ;
};

Fixture& fixture() {
  // The fixture itself is never destroyed; its outputs' folder is a static of its own, so it is
  // removed at exit (it was left in the temporary folder by every run).
  static const testing::TempDir dir;
  static Fixture* f = [] {
    auto* x = new Fixture;
    x->dir = dir.path();
    SimulateOptions o;
    o.grid_nx = o.grid_ny = 7;
    o.width = 256, o.height_px = 128, o.spp = 2, o.max_depth = 1, o.heldout = 8;
    const auto dir = shared_capture("foliage_point", "occluders_foliage_point_7x7", &x->scene, o);
    x->cap = std::make_shared<Capture>(load_capture(dir / "manifest.json"));
    x->held = load_capture(dir / "heldout.json");
    x->direct = quiet_direct(*x->cap);
    x->occ = build_occluders(*x->cap, x->direct.direct, x->direct.split.threshold);
    return x;
  }();
  return *f;
}

// Along scanlines of the ground crossing the plate's shadow (seen from the light's centre): where the
// scene's visibility changes and where the field's radiance toward the centre crosses 20, 50 and 80%
// of its lit level around that edge.
struct EdgeStats {
  double position_error = 0, width = 0;
  int edges = 0;
};

EdgeStats shadow_edges(const std::function<double(const Vec3&)>& value, const Scene& scene) {
  EdgeStats st;
  const double step = 2;
  for (double y = -240; y <= 240; y += 20) {
    std::vector<double> xs, v;
    std::vector<bool> lit;
    for (double x = -400; x <= 400; x += step) {
      const Vec3 p(x, y, kGround);
      xs.push_back(x), lit.push_back(!scene.occluded(p, kLightCentre + Vec3(0, 0, -5)));
      v.push_back(value(p));
    }
    for (size_t i = 1; i < xs.size(); ++i) {
      if (lit[i] == lit[i - 1]) continue;
      const double xt = 0.5 * (xs[i] + xs[i - 1]);
      std::vector<double> lv;
      std::vector<size_t> win;
      for (size_t k = 0; k < xs.size(); ++k)
        if (std::abs(xs[k] - xt) <= 1.5 * kSpacing) {
          win.push_back(k);
          if (lit[k]) lv.push_back(v[k]);
        }
      if (lv.empty()) continue;
      std::nth_element(lv.begin(), lv.begin() + lv.size() / 2, lv.end());
      const double level = lv[lv.size() / 2];
      // The crossing of `frac` of the level nearest to the true edge (1.5 spacings when none).
      auto crossing = [&](double frac) {
        double best = xt + 1.5 * kSpacing * (lit[i] ? -1 : 1);
        for (size_t a = 1; a < win.size(); ++a) {
          const double v0 = v[win[a - 1]] - frac * level, v1 = v[win[a]] - frac * level;
          if ((v0 < 0) == (v1 < 0)) continue;
          const double xc = xs[win[a - 1]] + step * v0 / (v0 - v1);
          if (std::abs(xc - xt) < std::abs(best - xt)) best = xc;
        }
        return best;
      };
      st.position_error += std::abs(crossing(0.5) - xt);
      st.width += std::abs(crossing(0.8) - crossing(0.2));
      ++st.edges;
    }
  }
  if (st.edges) st.position_error /= st.edges, st.width /= st.edges;
  return st;
}

// The field's radiance toward the light's centre.
EdgeStats shadow_edges(const DirectLight& d, const Scene& scene) {
  return shadow_edges([&](const Vec3& p) { return luminance(d.Li(p, normalize(kLightCentre - p))); }, scene);
}

TEST(Occluders, LayerAtTheLeavesHeight) {
  auto& f = fixture();
  ASSERT_EQ(f.occ.occluders.layers.size(), 1u) << f.occ.report.dump();
  const auto& l = f.occ.occluders.layers[0];
  // The leaves' centres lie at 285-315 mm; one sweep step is 12.7 mm.
  EXPECT_NEAR(l.height, 300, 20) << f.occ.report.dump();
  EXPECT_GT(l.consensus, 0.5);
}

// What the indirect part leaves out of its bounding mesh: points on the layer's opaque cells (and
// two cells around them), within a quarter of its height; not the ceiling above, not the clear cells.
TEST(Occluders, HoldsOnlyPointsOnOpaqueCellsNearTheLayer) {
  OccluderSet set;
  OccluderLayer l;
  l.cluster = 0, l.height = 300, l.origin = Vec2(-50, -50), l.cell = 10, l.nx = 10, l.ny = 10;
  l.transmittance.assign(100, 255);
  l.transmittance[5 * 10 + 5] = 0;  // one opaque cell: x, y in [0, 10)
  set.layers.push_back(l);
  const CapturePlane plane;
  EXPECT_TRUE(set.holds(plane, Vec3(5, 5, 300)));
  EXPECT_TRUE(set.holds(plane, Vec3(5, 5, 360)));      // within 75 mm of the layer
  EXPECT_TRUE(set.holds(plane, Vec3(-12, 5, 300)));    // two cells off
  EXPECT_FALSE(set.holds(plane, Vec3(-25, 5, 300)));   // clear cells only around it
  EXPECT_FALSE(set.holds(plane, Vec3(5, 5, 400)));     // above the band
  EXPECT_FALSE(set.holds(plane, Vec3(5, 5, 1800)));    // the ceiling
  EXPECT_FALSE(set.holds(plane, Vec3(500, 5, 300)));   // off the grid
}

// The foliage capture's bounding mesh is built without the stereo points on the leaves.
TEST(Occluders, LeafPointsStayOutOfTheBoundingMesh) {
  auto& f = fixture();
  ASSERT_FALSE(f.occ.occluders.empty());
  FieldBuildOptions o;
  o.indirect = true;
  o.indirect_options.progress = false;
  testing::TempDir dir;
  FieldBuildResult r = build_field(*f.cap, dir.path() / "f.pfield", o);
  ASSERT_TRUE(r.indirect);
  const size_t on_leaves = r.indirect->report.excluded_points, total = r.indirect->report.stereo.points;
  EXPECT_GT(on_leaves, 0u) << total << " points";
  EXPECT_LT(on_leaves, total);
}

TEST(Occluders, SharpShadowEdgeOnTheGroundAtSubSpacingAccuracy) {
  auto& f = fixture();
  DirectLight without = f.direct.direct;
  const EdgeStats a = shadow_edges(f.occ.direct, f.scene), b = shadow_edges(without, f.scene);
  ASSERT_GT(a.edges, 10);
  ASSERT_GT(b.edges, 10);
  RecordProperty("edge_error_mm", std::to_string(a.position_error));
  std::printf("shadow edge on the ground: with occluders error %.1f mm, 20-80%% width %.1f mm; without %.1f mm, %.1f mm\n",
              a.position_error, a.width, b.position_error, b.width);
  EXPECT_LT(a.position_error, 0.25 * kSpacing);
  EXPECT_LT(a.position_error, 0.5 * b.position_error);
  EXPECT_LT(a.width, 0.5 * kSpacing);
}

// The penumbra in the irradiance, which integrates the whole emitter: the 5 mm light's extent is a
// pixel's footprint (about 16 mm), whose penumbra through leaves at 300 mm onto the ground would be
// 17 mm wide, the true one 11 mm. The shadow's emitter shrinks the extent by that footprint.
TEST(Occluders, PointLightCastsAPenumbraNarrowerThanItsExtent) {
  auto& f = fixture();
  ASSERT_FALSE(f.occ.occluders.empty());
  const double scale = f.occ.occluders.layers[0].emitter_scale;
  EXPECT_LT(scale, 0.2);
  auto whole = std::make_shared<OccluderSet>(f.occ.occluders);
  for (auto& l : whole->layers) l.emitter_scale = 1;
  DirectLight soft = f.occ.direct;
  soft.set_occluders(whole);
  // The direct part alone (no indirect light), its irradiance about +Z.
  struct Dark final : IlluminationField {
    Rgb Li(const Vec3&, const Vec3&) const override { return Rgb(); }
    std::optional<LightSample> Sample(const Vec3&, const Vec3&, Vec2) const override { return std::nullopt; }
    double Pdf(const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
    std::string name() const override { return "dark"; }
  };
  auto dark = std::make_shared<Dark>();
  NonUniformField sharp(std::make_shared<DirectLight>(f.occ.direct), dark, 1.0),
      whole_extent(std::make_shared<DirectLight>(soft), dark, 1.0);
  auto irradiance = [](const IlluminationField& field) {
    return [&field](const Vec3& p) { return irradiance_at(field, p, Vec3(0, 0, 1), 32, 0, 1); };
  };
  const EdgeStats a = shadow_edges(irradiance(sharp), f.scene), b = shadow_edges(irradiance(whole_extent), f.scene);
  // The layer's own blur: the field's radiance toward the centre alone.
  const EdgeStats c = shadow_edges(f.occ.direct, f.scene);
  ASSERT_GT(a.edges, 10);
  std::printf("irradiance penumbra 20-80%%: emitter scale %.2f %.1f mm, whole extent %.1f mm, the layer's own (toward "
              "the centre) %.1f mm; edge error %.1f / %.1f mm\n",
              scale, a.width, b.width, c.width, a.position_error, b.position_error);
  EXPECT_LT(a.width, 0.5 * (b.width + c.width));
  EXPECT_LT(a.position_error, 0.25 * kSpacing);
  // At scale 0 every ray into the light is shadowed as the one toward its centroid: the shadow of a
  // point, the same whichever part of the extent a sample lands on.
  DirectLight bare = f.occ.direct;
  bare.set_occluders(nullptr);
  const auto& layer = f.occ.occluders.layers[0];
  const Vec3 light = f.occ.direct.clusters()[layer.cluster].position;
  int checked = 0, partial = 0;
  for (double x = -300; x <= 300; x += 7.5) {
    const Vec3 p(x, 0.3 * x - 20, kGround);
    const Vec3 wc = normalize(light - p);
    const float tc = layer.along(Vec2(p.x, p.y), p.z, Vec2(wc.x, wc.y), wc.z);
    partial += tc > 0.05f && tc < 0.95f;
    for (int k = 0; k < 16; ++k) {
      auto smp = f.occ.direct.Sample(p, Vec2((k % 4 + 0.5) / 4, (k / 4 + 0.5) / 4));
      if (!smp) continue;
      const double open = luminance(bare.Li(p, smp->w));
      if (!(open > 0)) continue;
      EXPECT_NEAR(luminance(f.occ.direct.Li(p, smp->w)) / open, tc, 2e-3) << x;
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
  EXPECT_GT(partial, 3);
}

// The direct irradiance of a diffuse ground square (the relight layout's, 1 m at z = -100) from the
// point light: the scene's visibility for the truth, the field's radiance toward the light for the
// fields (both up to the same factor, the light's intensity over r^2 being common to them).
double ground_rel_rmse(const DirectLight& d, const Scene& scene) {
  std::vector<double> et, ef;
  for (double y = -480; y <= 480; y += 8)
    for (double x = -480; x <= 480; x += 8) {
      const Vec3 p(x, y, kGround), w = normalize(kLightCentre - p);
      const double g = w.z / length_squared(kLightCentre - p);
      et.push_back(scene.occluded(p, kLightCentre + Vec3(0, 0, -5)) ? 0.0 : g);
      ef.push_back(luminance(d.Li(p, w)) * g);
    }
  // The field's radiance scale: its mean over the points the truth sees lit.
  double sf = 0, st = 0;
  for (size_t i = 0; i < et.size(); ++i)
    if (et[i] > 0) sf += ef[i], st += et[i];
  const double k = sf > 0 ? st / sf : 1;
  double se = 0, mt = 0;
  for (size_t i = 0; i < et.size(); ++i) se += (k * ef[i] - et[i]) * (k * ef[i] - et[i]), mt += et[i];
  return std::sqrt(se / et.size()) / (mt / et.size());
}

TEST(Occluders, GroundIrradianceCloserToTheTruth) {
  auto& f = fixture();
  // Also the unshadowed samples without their layer (no shadows at all): the interpolated shadows
  // of today's field score worse than none on this metric, so beating them alone proves little.
  DirectLight bare = f.occ.direct;
  bare.set_occluders(nullptr);
  const double a = ground_rel_rmse(f.occ.direct, f.scene), b = ground_rel_rmse(f.direct.direct, f.scene),
               c = ground_rel_rmse(bare, f.scene);
  std::printf("ground direct irradiance rel RMSE: with occluders %.4f, without %.4f, unshadowed samples alone %.4f\n",
              a, b, c);
  EXPECT_LT(a, 0.8 * b);
  EXPECT_LT(a, 0.95 * c);
}

// Held-out probes: the upward irradiance they measure (the light seen or hidden by the leaves at
// the held-out position itself, between the training probes).
TEST(Occluders, HeldOutUpwardIrradianceImproves) {
  auto& f = fixture();
  auto icap = std::make_shared<Capture>(indirect_capture(*f.cap, f.direct.used_masks));
  auto indirect = std::make_shared<UniformLightField>(icap);
  NonUniformField with(std::make_shared<DirectLight>(f.occ.direct), indirect, 0.5);
  NonUniformField without(std::make_shared<DirectLight>(f.direct.direct), indirect, 0.5);
  double ea = 0, eb = 0;
  int n = 0;
  for (const auto& p : f.held.probes) {
    auto a = probe_errors(predict_probe(with, p.position, f.cap->map), p.image.to_image(), f.cap->map);
    auto b = probe_errors(predict_probe(without, p.position, f.cap->map), p.image.to_image(), f.cap->map);
    ea += std::abs(a.irradiance_pred[0] - a.irradiance_true[0]) / a.irradiance_true[0];
    eb += std::abs(b.irradiance_pred[0] - b.irradiance_true[0]) / b.irradiance_true[0];
    ++n;
  }
  std::printf("held-out +Z irradiance error: with occluders %.4f, without %.4f (%d probes)\n", ea / n, eb / n, n);
  EXPECT_LT(ea, 0.8 * eb);
}

TEST(Occluders, SameLayersAndSamplesOnOneAndFourThreads) {
  auto& f = fixture();
  std::vector<uint8_t> bytes[2], samples[2];
  int i = 0;
  for (int threads : {1, 4}) {
    testing::run_on_threads(threads, [&] {
      auto r = build_occluders(*f.cap, f.direct.direct, f.direct.split.threshold);
      ByteWriter w, d;
      r.occluders.serialize(w);
      r.direct.serialize(d);
      bytes[i] = w.data(), samples[i] = d.data();
    });
    ++i;
  }
  ASSERT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
  EXPECT_EQ(samples[0], samples[1]);
}

// The capture read from a scratch file (capture/capture.h, `build --resident-probes`): its pages
// are given back probe by probe and the silhouette test's background is computed a probe at a time,
// yet the layers and the unshadowed samples are the same bytes.
TEST(Occluders, SameLayersAndSamplesFromAScratchFile) {
  auto& f = fixture();
  testing::TempDir scratch;
  CaptureLoadOptions lo;
  lo.spill = true;
  lo.spill_dir = scratch.path();
  const Capture cap = load_capture(f.cap->manifest.path, lo);
  ASSERT_TRUE(probes_spilled(cap));
  const DirectBuildResult direct = quiet_direct(cap);
  ByteWriter a, b, da, db;
  f.direct.direct.serialize(da);
  direct.direct.serialize(db);
  EXPECT_EQ(da.data(), db.data()) << "the direct part";
  auto r = build_occluders(cap, direct.direct, direct.split.threshold);
  f.occ.occluders.serialize(a);
  r.occluders.serialize(b);
  ASSERT_FALSE(a.data().empty());
  EXPECT_EQ(a.data(), b.data());
  ByteWriter sa, sb;
  f.occ.direct.serialize(sa);
  r.direct.serialize(sb);
  EXPECT_EQ(sa.data(), sb.data()) << "the unshadowed samples";
}

TEST(Occluders, StoredAsARequiredChunkAndExported) {
  auto& f = fixture();
  FieldBuildOptions o;
  o.indirect = false;
  o.direct.progress = false;
  const auto path = f.dir / "plate.pfield";
  build_field(*f.cap, path, o);
  PfieldReader rd(path);
  ASSERT_TRUE(rd.has(fourcc("OCCL")));
  auto meta = read_pfield_meta(rd);
  auto bytes = rd.chunk(fourcc("META"));
  auto j = nlohmann::json::parse(bytes.begin(), bytes.end());
  const auto req = j["required_chunks"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(req.begin(), req.end(), "OCCL"), req.end());
  DirectLight d = read_pfield_direct(rd, meta.probes);
  ASSERT_TRUE(d.occluders());
  EXPECT_EQ(d.occluders()->layers.size(), f.occ.occluders.layers.size());
  // The shadow's emitter comes back from META (not OCCL, whose layout older readers check).
  ASSERT_TRUE(j.contains("occluder_emitter_scale"));
  for (size_t k = 0; k < f.occ.occluders.layers.size(); ++k)
    EXPECT_EQ(d.occluders()->layers[k].emitter_scale, f.occ.occluders.layers[k].emitter_scale);
  for (const char* bad : {"[[0, 1.5]]", "[[0]]", "{\"0\": 0.5}", "[[0, \"x\"]]"}) {
    auto jb = j;
    jb["occluder_emitter_scale"] = nlohmann::json::parse(bad);
    const std::string text = jb.dump();
    copy_with_chunk(rd, "META", std::vector<uint8_t>(text.begin(), text.end()), f.dir / "bad_scale.pfield");
    try {
      read_pfield_direct(PfieldReader(f.dir / "bad_scale.pfield"), meta.probes);
      ADD_FAILURE() << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("occluder_emitter_scale"), std::string::npos) << e.what();
    }
  }
  // The field read back casts the same shadow as the one built.
  const Vec3 x(40, -60, kGround);
  const double la = luminance(d.Li(x, normalize(kLightCentre - x))), lb = luminance(f.occ.direct.Li(x, normalize(kLightCentre - x)));
  EXPECT_NEAR(la, lb, 2e-3 * std::max(lb, 1e-6));  // samples are stored as half floats
  // --no-occluders: no chunk.
  o.occluders = false;
  build_field(*f.cap, f.dir / "plain.pfield", o);
  EXPECT_FALSE(PfieldReader(f.dir / "plain.pfield").has(fourcc("OCCL")));
  // Export: triangles over the opaque cells, at the layer's height.
  auto tri = occluder_triangles(*d.occluders(), d.plane());
  ASSERT_FALSE(tri.triangles.empty());
  for (const auto& v : tri.vertices) EXPECT_NEAR(v.z, d.occluders()->layers[0].height, 1e-6);
  write_occluders(*d.occluders(), d.plane(), f.dir / "occ.ply");
  write_occluders(*d.occluders(), d.plane(), f.dir / "occ.obj");
  EXPECT_TRUE(std::filesystem::exists(f.dir / "occ_layer0.exr"));
  EXPECT_THROW(write_occluders(*d.occluders(), d.plane(), f.dir / "occ.stl"), Error);
  // The viewer's document and the Blender rig carry the same triangles.
  auto doc = scene_document(path, *f.cap, nullptr);
  ASSERT_EQ(doc["occluders"].size(), 1u);
  EXPECT_EQ(doc["occluders"][0]["triangles"].size(), 3 * tri.triangles.size());
  RigOptions ro;
  RigSummary rs = write_blender_rig(f.dir / "rig", d, nullptr, ro);
  EXPECT_EQ(rs.occluder_triangles, tri.triangles.size());
  std::ifstream rig_file(f.dir / "rig" / "rig.json");
  auto rig = nlohmann::json::parse(rig_file);
  EXPECT_EQ(rig["occluders"]["triangles"].size(), tri.triangles.size());
  // Its emitter is as bright as the unoccluded light: brighter than one fitted without the layer,
  // which averages the probes' shadowed views in.
  DirectLight plain = read_pfield_direct(PfieldReader(f.dir / "plain.pfield"), meta.probes);
  const float with = fit_emitters(d)[0].radiance.g, without = fit_emitters(plain)[0].radiance.g;
  EXPECT_GT(with, 1.02f * without) << with << " vs " << without;
}

TEST(Occluders, CorruptChunkRefused) {
  auto& f = fixture();
  ByteWriter w;
  f.occ.occluders.serialize(w);
  auto good = w.data();
  const size_t nc = f.direct.direct.clusters().size();
  ASSERT_FALSE(f.occ.occluders.empty());
  {
    ByteReader r(good, "OCCL");
    EXPECT_EQ(OccluderSet::deserialize(r, nc).layers.size(), f.occ.occluders.layers.size());
  }
  {
    ByteReader r(good, "OCCL");  // names a cluster the field does not have
    EXPECT_THROW(OccluderSet::deserialize(r, f.occ.occluders.layers[0].cluster), Error);
  }
  auto longer = good;
  longer.push_back(0);
  ByteReader r2(longer, "OCCL");
  EXPECT_THROW(OccluderSet::deserialize(r2, nc), Error);
  auto shorter = good;
  shorter.pop_back();
  ByteReader r3(shorter, "OCCL");
  EXPECT_THROW(OccluderSet::deserialize(r3, nc), Error);
}

// builtin:foliage_point on its own 13x13 grid at CI size (256x128, 8 spp: at 2 spp a probe sees the
// sub-pixel light in about half its renders; three bounces, as the board needs one more than the
// probes to see the same walls) with the white board (64x64 at 256 spp: at 16 its noise was most of
// every field's error) and the relight folder (80x60, truth at 512 spp), through the CLI as a user
// makes it: the stage-irradiance, relight and quarter-grid comparisons (docs/benchmarks.md
// has them at the sizes).
fs::path foliage_grid_capture() {
  return testing::shared_test_folder("occluders_foliage_point_13x13_8spp_d3", [](const fs::path& out) {
    auto r = testing::run_cli({"simulate", "builtin:foliage_point", "-o", out.string(), "--spp", "8", "--max-depth",
                               "3", "--whiteboard", "--whiteboard-size", "64", "--whiteboard-spp", "256", "--relight",
                               "--relight-size", "80x60", "--relight-spp", "512"});
    if (r.exit_code != 0) throw Error("simulate: " + r.err);
  });
}

// The manifest of the probes with even grid indices in x and y (ids p + iy * 13 + ix).
fs::path quarter_manifest(const fs::path& dir, const fs::path& out) {
  std::ifstream in(dir / "manifest.json");
  auto m = nlohmann::json::parse(in);
  nlohmann::json keep = nlohmann::json::array();
  for (const auto& p : m["probes"]) {
    const int i = std::stoi(p["id"].get<std::string>().substr(1));
    if ((i % 13) % 2 == 0 && (i / 13) % 2 == 0) {
      auto q = p;
      q["image"] = (dir / p["image"].get<std::string>()).string();
      keep.push_back(q);
    }
  }
  m["probes"] = keep;
  std::ofstream(out) << m.dump();
  return out;
}

struct FieldScores {
  double stage = 0, relight = 0, relight_mean = 0;
};

// Builds a field of `manifest` (indirect part: the uniform field, as docs/benchmarks.md) and scores
// it on the board and the relight layout.
FieldScores field_scores(const fs::path& cap, const fs::path& manifest, const fs::path& work, bool occluders) {
  const fs::path f = work / (manifest.stem().string() + (occluders ? "_occ" : "_plain") + ".pfield");
  std::vector<std::string> b = {"build", manifest.string(), "-o", f.string(), "--no-indirect", "-q"};
  if (!occluders) b.push_back("--no-occluders");
  auto r = testing::run_cli(b);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  FieldScores s;
  r = testing::run_cli({"eval", f.string(), "--whiteboard", (cap / "whiteboard.exr").string(), "--stage",
                        "-250,250,-250,250", "--board-spp", "256", "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  s.stage = nlohmann::json::parse(r.out)["stage_irradiance"]["error"].get<double>();
  r = testing::run_cli({"render", (cap / "relight" / "scene.gltf").string(), "--light", f.string(), "--spp", "64",
                        "--size", "80x60", "--no-caustics", "--compare", (cap / "relight" / "truth.exr").string(), "-o",
                        (work / (f.stem().string() + ".exr")).string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  s.relight = j["rel_rmse"].get<double>(), s.relight_mean = j["mean_ratio"].get<double>();
  return s;
}

// Issue 12's targets at CI size: with occluders the stage irradiance and the relight beat the field
// without them, the relight beats one HDRI (the centre probe) by far and keeps its brightness, and a
// quarter of the probes keeps both errors near the full grid's. Measured (2026-12-21, the same
// capture by the CLI): stage 0.171 with occluders, 0.336 without (0.51x), quarter grid 0.177 (1.03x);
// relight 0.265 (mean ratio 1.004), 0.371 without, quarter grid 0.236 (0.89x), one HDRI 5.14.
TEST(OccludersFoliageGrid, StageIrradianceAndRelightWithOccludersOnTheFullAndQuarterGrid) {
  const fs::path cap = foliage_grid_capture();
  testing::TempDir work;
  const fs::path full = cap / "manifest.json", quarter = quarter_manifest(cap, work.path() / "quarter.json");
  const FieldScores with = field_scores(cap, full, work.path(), true), without = field_scores(cap, full, work.path(), false);
  const FieldScores q = field_scores(cap, quarter, work.path(), true);
  auto r = testing::run_cli({"render", (cap / "relight" / "scene.gltf").string(), "--light", full.string(), "--field",
                             "single", "--probe", "p084", "--spp", "64", "--size", "80x60", "--no-caustics", "--compare",
                             (cap / "relight" / "truth.exr").string(), "-o", (work.path() / "single.exr").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double single = nlohmann::json::parse(r.out)["rel_rmse"].get<double>();
  std::printf("stage irradiance: with occluders %.4f, without %.4f, quarter grid %.4f; relight rel RMSE: with %.4f "
              "(mean ratio %.3f), without %.4f, quarter grid %.4f, one HDRI %.4f\n",
              with.stage, without.stage, q.stage, with.relight, with.relight_mean, without.relight, q.relight, single);
  // The stage bound is 0.5x at 1024 directions; here 256 directions and an 8-spp capture.
  EXPECT_LT(with.stage, 0.7 * without.stage);
  EXPECT_LT(with.relight, 0.85 * without.relight);
  EXPECT_LT(with.relight, 0.6 * single);
  EXPECT_NEAR(with.relight_mean, 1.0, 0.1);
  EXPECT_LT(q.stage, 1.3 * with.stage);
  EXPECT_LT(q.relight, 1.3 * with.relight);
}

// builtin:hard_plate (a 214 x 184 mm grey plate at 281-283 mm under an 80 mm area light at 750 mm),
// its own 9x9 grid at 62.5 mm, 256x128, 4 spp, three bounces (the plate lit from below by the table,
// no darker than the ceiling behind it): no silhouettes, so the layer's height comes from the
// cross-validated sweep of cue (a) alone.
struct PlateFixture {
  Scene scene;
  std::shared_ptr<Capture> cap;
  fs::path whiteboard;
  DirectBuildResult direct;
  OccluderBuildResult occ;
};

PlateFixture& plate_fixture() {
  static PlateFixture* f = [] {
    auto* x = new PlateFixture;
    SimulateOptions o;
    o.grid_nx = o.grid_ny = 9;
    o.width = 256, o.height_px = 128, o.spp = 4, o.max_depth = 3, o.heldout = 0;
    o.whiteboard = true, o.whiteboard_size = 64, o.whiteboard_spp = 16;
    const auto dir = shared_capture("hard_plate", "occluders_hard_plate_9x9", &x->scene, o);
    x->whiteboard = dir / "whiteboard.exr";
    x->cap = std::make_shared<Capture>(load_capture(dir / "manifest.json"));
    x->direct = quiet_direct(*x->cap);
    x->occ = build_occluders(*x->cap, x->direct.direct, x->direct.split.threshold);
    return x;
  }();
  return *f;
}

constexpr double kPlateHeight = 282;

// Stage irradiance on the plate's stage (32x32 board pixels, 256 directions) of the field with the
// direct part `with` and of the one with the build's own direct part, over the same uniform indirect.
std::pair<StageIrradiance, StageIrradiance> stage_with_and_without(const Capture& cap, const DirectBuildResult& direct,
                                                                   std::shared_ptr<const DirectLight> with,
                                                                   const fs::path& whiteboard) {
  auto indirect = std::make_shared<UniformLightField>(std::make_shared<Capture>(indirect_capture(cap, direct.used_masks)));
  const Board board = board_from_image(read_image(whiteboard), Stage{-250, 250, -250, 250});
  StageIrradianceOptions so;
  so.spp = 256, so.max_size = 32, so.progress = false;
  return {stage_irradiance(NonUniformField(std::move(with), indirect, 0.5), cap.plane, board, so),
          stage_irradiance(NonUniformField(std::make_shared<DirectLight>(direct.direct), indirect, 0.5), cap.plane, board, so)};
}



// The layer is made from cue (a) alone when it predicts the other checkerboard half's views of the
// light clearly better than no layer. The cross-validated error is flat over 100-400 mm on this
// scene and its least value moved with the capture's noise (113-353 mm on four captures, 349 mm
// here, plate at 281-283); the least value of its moving mean over heights fell at 250-309 mm on all
// of them (docs/occluders.md), so the height is checked, loosely.
TEST(OccludersHardPlate, LayerFromCueAAloneWhenItPredictsTheOtherProbes) {
  auto& f = plate_fixture();
  const auto& layers = f.occ.report["layers"];
  ASSERT_EQ(layers.size(), 1u);
  EXPECT_FALSE(layers[0].value("silhouettes", true)) << "the plate is no darker than the ceiling behind it";
  ASSERT_EQ(f.occ.occluders.layers.size(), 1u) << "a layer from cue (a) alone";
  const auto& cv = layers[0]["cross_validation"];
  std::printf("hard plate layer height %.1f mm (plate 281-283); cross-validated error %.1f, no layer %.1f, t %.2f\n",
              f.occ.occluders.layers[0].height, cv["error"].get<double>(), cv["no_layer_error"].get<double>(),
              cv["paired_t"].get<double>());
  EXPECT_LT(cv["ratio"].get<double>(), 0.5);
  // The threshold is the one-sided Bonferroni level over the sweep's 48 heights at a family-wise 1%
  // (t quantile, 80 degrees of freedom), not a number chosen on this scene.
  EXPECT_NEAR(cv["min_paired_t"].get<double>(), 3.683, 0.005);
  EXPECT_GE(cv["paired_t"].get<double>(), cv["min_paired_t"].get<double>());
  EXPECT_NEAR(f.occ.occluders.layers[0].height, kPlateHeight, 50);
}

TEST(OccludersHardPlate, StageIrradianceImproves) {
  auto& f = plate_fixture();
  const auto [a, b] = stage_with_and_without(*f.cap, f.direct, std::make_shared<DirectLight>(f.occ.direct), f.whiteboard);
  std::printf("hard plate stage irradiance error: with occluders %.4f (noise %.4f), without %.4f (noise %.4f)\n",
              a.error, a.noise, b.error, b.noise);
  EXPECT_LT(a.error, 0.65 * b.error);
}

// A view into the light is blocked when its luminance is below half the light's: the occluder's edge
// crosses the pixel's centre. With the split's threshold (a few percent of the light) as the cut, a
// view stayed lit until the plate covered nearly all of the pixel, and the layer's opaque area was
// 0.91x the plate's projection on this capture (docs/occluders.md). The plate (180 x 130 mm at 282 mm,
// render/scenes_shadows.cpp) projected from the light's centre onto the layer's height is the area a
// layer there must hold to cast its shadow.
TEST(OccludersHardPlate, OpaqueAreaMatchesThePlatesProjection) {
  auto& f = plate_fixture();
  ASSERT_EQ(f.occ.occluders.layers.size(), 1u);
  const OccluderLayer& l = f.occ.occluders.layers[0];
  double opaque = 0;
  for (uint8_t t : l.transmittance) opaque += 1 - t / 255.0;
  opaque *= l.cell * l.cell;
  const double light = f.direct.direct.clusters()[l.cluster].height;
  const double s = (light - l.height) / (light - kPlateHeight);
  const double want = 180.0 * 130.0 * s * s;
  std::printf("hard plate layer at %.1f mm: opaque area %.0f mm^2, the plate's projection there %.0f mm^2 (%.3fx)\n",
              l.height, opaque, want, opaque / want);
  EXPECT_NEAR(opaque / want, 1.0, 0.08);
}

// At 512x256 the plate's light is resolved: its cluster gets a fitted plane of its own (oriented),
// which the occluder builder used to skip, so the plate cast no sharp shadow at all. An oriented
// cluster whose extent lies above every candidate layer is swept like a parallel one; its layer is
// applied by Li's oriented branch, and the file lists OCOR as a required chunk so that an older
// reader refuses it (docs/pfield-format.md).
TEST(OccludersHardPlate, OrientedLightResolvedAtHigherResolutionGetsItsLayer) {
  Scene scene;
  SimulateOptions o;
  o.grid_nx = o.grid_ny = 9;
  o.width = 512, o.height_px = 256, o.spp = 4, o.max_depth = 1, o.heldout = 0;
  o.whiteboard = true, o.whiteboard_size = 32, o.whiteboard_spp = 16;
  const auto dir = shared_capture("hard_plate", "occluders_hard_plate_9x9_512", &scene, o);
  const Capture cap = load_capture(dir / "manifest.json");
  const auto direct = quiet_direct(cap);
  ASSERT_EQ(direct.direct.clusters().size(), 1u);
  ASSERT_TRUE(direct.direct.clusters()[0].oriented) << "the 80 mm light is resolved at 512x256";
  FieldBuildOptions fo;
  fo.indirect = false;
  fo.direct.progress = false;
  const testing::TempDir out;
  build_field(cap, out.path() / "f.pfield", fo);
  PfieldReader rd(out.path() / "f.pfield");
  const auto meta = read_pfield_meta(rd);
  auto bytes = rd.chunk(fourcc("META"));
  const auto req = nlohmann::json::parse(bytes.begin(), bytes.end())["required_chunks"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(req.begin(), req.end(), "OCOR"), req.end());
  auto with = std::make_shared<DirectLight>(read_pfield_direct(rd, meta.probes));
  ASSERT_TRUE(with->occluders());
  ASSERT_EQ(with->occluders()->layers.size(), 1u);
  std::printf("hard plate at 512x256: layer at %.1f mm (plate 281-283)\n", with->occluders()->layers[0].height);
  const auto [a, b] = stage_with_and_without(cap, direct, with, dir / "whiteboard.exr");
  std::printf("hard plate at 512x256, stage irradiance error: with occluders %.4f, without %.4f\n", a.error, b.error);
  EXPECT_LT(a.error, 0.65 * b.error);
  EXPECT_NEAR(a.mean_field / a.mean_board, 1.0, 0.05) << "the unshadowed samples are shadowed again by the layer";
  // An OCOR naming a cluster without a layer, or with trailing bytes, is refused.
  for (const std::vector<uint8_t>& bad : {std::vector<uint8_t>{1, 0, 0, 0, 7, 0, 0, 0},
                                          std::vector<uint8_t>{1, 0, 0, 0, 0, 0, 0, 0, 0}}) {
    copy_with_chunk(rd, "OCOR", bad, out.path() / "bad.pfield");
    try {
      read_pfield_direct(PfieldReader(out.path() / "bad.pfield"), meta.probes);
      ADD_FAILURE() << "a damaged OCOR was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("OCOR"), std::string::npos) << e.what();
    }
  }
}

TEST(OccludersHardPlate, SameLayerOnOneAndFourThreads) {
  auto& f = plate_fixture();
  std::vector<uint8_t> bytes[2];
  int i = 0;
  for (int threads : {1, 4}) {
    testing::run_on_threads(threads, [&] {
      ByteWriter w;
      build_occluders(*f.cap, f.direct.direct, f.direct.split.threshold).occluders.serialize(w);
      bytes[i++] = w.data();
    });
  }
  ASSERT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
}

// The null of the cross-validated statistic (docs/occluders.md): builtin:outside_lights has no
// occluder, but one cluster (two squares' support) has ~2000 views of its support "blocked" (its
// gaps). The sweep of cue (a) alone, run on every swept cluster whatever its cues, stays below the
// acceptance threshold there (0.25 in the null runs, 4 spp, seed 1), and no layer is made.
TEST(OccludersNull, NoOccluderGivesNoLayerAndTheStatisticStaysBelowItsThreshold) {
  Scene scene;
  SimulateOptions o;
  o.grid_nx = o.grid_ny = 9;
  o.width = 256, o.height_px = 128, o.spp = 4, o.heldout = 0;
  const auto dir = shared_capture("outside_lights", "occluders_outside_lights_9x9", &scene, o);
  const Capture cap = load_capture(dir / "manifest.json");
  const auto direct = quiet_direct(cap);
  OccluderOptions oo;
  oo.cross_validate_every_cluster = true, oo.progress = false;
  const auto occ = build_occluders(cap, direct.direct, direct.split.threshold, oo);
  EXPECT_TRUE(occ.occluders.empty());
  int informative = 0;
  double max_t = -INFINITY;
  for (const auto& l : occ.report["layers"]) {
    if (!l.contains("cross_validation_any")) continue;
    const auto& cv = l["cross_validation_any"];
    informative += cv["no_layer_error"].get<double>() >= 100;
    max_t = std::max(max_t, cv["paired_t"].get<double>());
    std::printf("outside_lights cluster %d: %g views blocked, paired t %.3f\n", l.value("cluster", -1),
                cv["no_layer_error"].get<double>(), cv["paired_t"].get<double>());
  }
  EXPECT_GE(informative, 1) << "no cluster with blocked views: the null says nothing";
  // The Bonferroni level of the sweep (81 probes, 48 heights, family-wise 1%).
  EXPECT_LT(max_t, 3.683);
}

}  // namespace
}  // namespace pf
