#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>

#include "capture/capture.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/probe_fields.h"
#include "indirect/bounding_mesh.h"
#include "indirect/indirect_light.h"
#include "indirect/mesh_tracer.h"
#include "indirect/sphere_hull.h"
#include "indirect/stereo.h"
#include "indirect/synthetic_room.h"
#include "io/image_io.h"
#include "segment/split.h"
#include "testing/testing.h"

namespace pf {
namespace {

using testing::analytic_probe;

Manifest grid_manifest(int n, double half, const std::string& prefix) {
  Manifest m;
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) {
      ProbeEntry e;
      e.id = prefix + std::to_string(iy * n + ix);
      e.position = Vec3(-half + 2 * half * ix / (n - 1), -half + 2 * half * iy / (n - 1), 0);
      m.probes.push_back(e);
    }
  return m;
}

Capture room_capture(const SyntheticRoom& room, int n, double half, int w, int h) {
  Manifest m = grid_manifest(n, half, "p");
  std::vector<Image> imgs;
  for (const auto& e : m.probes)
    imgs.push_back(analytic_probe(e.position, w, h, [&](const Vec3& p, const Vec3& d) { return room.radiance(p, d); }));
  return make_capture(std::move(m), std::move(imgs));
}

// Mean held-out indirect error (eval's block metric) of a field over probe images given in memory.
double heldout_indirect(const IlluminationField& f, const std::vector<Vec3>& pos, const std::vector<Image>& truth,
                        const SphereMap& map) {
  std::vector<ProbeErrors> errs;
  for (size_t i = 0; i < pos.size(); ++i) errs.push_back(probe_errors(predict_probe(f, pos[i], map), truth[i], map));
  return summarise(errs).indirect;
}

struct RadialError {
  double median = 0, p90 = 0;
};
RadialError radial_error(const IndirectLight& light, const SyntheticRoom& room) {
  std::vector<double> e;
  for (const Vec3& d : fibonacci_directions(4000)) {
    double truth = room.trace(light.centre(), d);
    double got = light.depth(d);
    e.push_back(std::abs(got - truth) / truth);
  }
  std::sort(e.begin(), e.end());
  return {e[e.size() / 2], e[size_t(0.9 * (e.size() - 1))]};
}

TEST(IndirectRoom, LShapedRoomReconstructedAndBeatsUniform) {
  SyntheticRoom room;
  const int W = 256, H = 128;
  auto cap = std::make_shared<Capture>(room_capture(room, 5, 250, W, H));
  auto masks = threshold_masks(*cap, 50.0);
  IndirectOptions opts;
  opts.progress = false;
  IndirectLight light = build_indirect(*cap, masks, opts);
  RadialError re = radial_error(light, room);
  std::printf("stereo: %zu features, %zu pair matches, %zu tracks, %zu points, residual %.2f px; mesh: %s\n",
              light.report.stereo.features, light.report.stereo.pair_matches, light.report.stereo.tracks,
              light.report.stereo.points, light.report.stereo.median_residual_px, light.mesh_report().c_str());
  std::printf("radial error: median %.4f p90 %.4f; times %.2f %.2f %.2f %.2f s\n", re.median, re.p90,
              light.report.seconds_features, light.report.seconds_stereo, light.report.seconds_mesh,
              light.report.seconds_texture);
  EXPECT_EQ(light.kind(), MeshKind::Reconstructed) << light.mesh_report();
  EXPECT_LT(re.median, 0.02);
  EXPECT_LT(re.p90, 0.05);

  // Held-out probes off the grid: the bounding mesh beats the uniform light field's parallax ghosts.
  std::vector<Vec3> held = {{-180, 60, 0}, {40, -190, 0}, {150, 170, 0}, {-60, -70, 0}, {210, -20, 0}};
  std::vector<Image> truth;
  for (const auto& p : held)
    truth.push_back(analytic_probe(p, W, H, [&](const Vec3& q, const Vec3& d) { return room.radiance(q, d); }));
  UniformLightField uniform(cap);
  double e_ind = heldout_indirect(light, held, truth, cap->map);
  double e_uni = heldout_indirect(uniform, held, truth, cap->map);
  std::printf("held-out indirect error: indirect %.4f uniform %.4f\n", e_ind, e_uni);
  EXPECT_LT(e_ind, e_uni);
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {

// Every other probe of two_lights' 7x7 grid: ix, iy in {0, 2, 4, 6}.
Capture sparse_two_lights(const std::filesystem::path& dir) {
  Manifest m = load_manifest(dir / "manifest.json");
  Manifest sub = m;
  sub.probes.clear();
  for (int iy = 0; iy < 7; iy += 2)
    for (int ix = 0; ix < 7; ix += 2) sub.probes.push_back(m.probes[iy * 7 + ix]);
  return load_capture(sub);
}

TEST(IndirectTwoLights, SparseSubsetBeatsUniform) {
  PF_REQUIRE_DATA(dir, "two_lights");
  auto cap = std::make_shared<Capture>(sparse_two_lights(dir));
  ASSERT_EQ(cap->probes.size(), 16u);
  auto masks = threshold_masks(*cap, 50.0);
  IndirectOptions opts;
  opts.progress = false;
  IndirectLight light = build_indirect(*cap, masks, opts);
  std::printf("stereo: %zu features, %zu pair matches, %zu tracks, %zu points; mesh: %s\n", light.report.stereo.features,
              light.report.stereo.pair_matches, light.report.stereo.tracks, light.report.stereo.points,
              light.mesh_report().c_str());
  EXPECT_EQ(light.kind(), MeshKind::Reconstructed) << light.mesh_report();
  Manifest held = load_manifest(dir / "heldout.json", ManifestKind::Positions);
  std::vector<Vec3> pos;
  std::vector<Image> truth;
  for (const auto& e : held.probes) {
    pos.push_back(e.position);
    truth.push_back(read_image(e.image));
  }
  UniformLightField uniform(cap);
  double e_ind = heldout_indirect(light, pos, truth, cap->map);
  double e_uni = heldout_indirect(uniform, pos, truth, cap->map);
  std::printf("held-out indirect error (sparse 4x4): indirect %.4f uniform %.4f\n", e_ind, e_uni);
  // The room of two_lights is a box: the mesh must find its walls, floor and ceiling.
  SyntheticRoom box;
  box.a_lo = Vec3(-1200, -1200, -100), box.a_hi = Vec3(1200, 1200, 1800);
  box.b_lo = box.b_hi = Vec3(1e5, 1e5, 1e5);
  RadialError re = radial_error(light, box);
  std::printf("radial error vs the room: median %.4f p90 %.4f\n", re.median, re.p90);
  EXPECT_LT(re.median, 0.05);
  EXPECT_LT(e_ind, e_uni);
}

// The plane sweep's confidence test on few probes (HdrRealistic.BracketsCoveringTheLights... runs
// on the same 3x3 sub-grid): two_lights' plain table, 100 mm under the stage, has no stereo point,
// and the box leaves it at 87 mm. Measured 2026-12-20: the in-sample paired z of the sweep's best
// (99.1 mm) was 4.46, under the 5 standard errors that the minimum's selection bias required, and
// the table stayed at 87 mm (floor radial error 0.13); cross-validated over two halves of the
// face's directions, z 3.63 against 3 (the walls' wrong moves: <= 1.31), and it moves to 99.1 mm.
TEST(IndirectTwoLights, TableUnderNineProbesIsPlacedByTheSweep) {
  PF_REQUIRE_DATA(dir, "two_lights");
  Manifest m = load_manifest(dir / "manifest.json");
  Manifest sub = m;
  sub.probes.clear();
  for (int iy = 0; iy < 7; iy += 3)
    for (int ix = 0; ix < 7; ix += 3) sub.probes.push_back(m.probes[iy * 7 + ix]);
  const Capture cap = load_capture(sub);
  ASSERT_EQ(cap.probes.size(), 9u);
  IndirectOptions opts;
  opts.progress = false;
  IndirectLight light = build_indirect(cap, split_direct_indirect(cap).masks, opts);
  ASSERT_EQ(light.kind(), MeshKind::Reconstructed) << light.mesh_report();
  SyntheticRoom box;
  box.a_lo = Vec3(-1200, -1200, -100), box.a_hi = Vec3(1200, 1200, 1800);
  box.b_lo = box.b_hi = Vec3(1e5, 1e5, 1e5);
  std::vector<double> e;
  for (const Vec3& d : fibonacci_directions(4000)) {
    if (d.z > -0.3) continue;  // the table: every direction more than 17 degrees below the horizon
    const double truth = box.trace(light.centre(), d);
    e.push_back(std::abs(light.depth(d) - truth) / truth);
  }
  std::sort(e.begin(), e.end());
  std::printf("9 probes: %s; table radial error median %.4f\n", light.mesh_report().c_str(), e[e.size() / 2]);
  EXPECT_LT(e[e.size() / 2], 0.05);
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {

TEST(IndirectRoom, UntexturedRoomFallsBackAndSaysSo) {
  SyntheticRoom room;
  room.textured = false;
  auto cap = room_capture(room, 3, 250, 128, 64);
  IndirectOptions opts;
  opts.progress = false;
  IndirectLight light = build_indirect(cap, threshold_masks(cap, 50.0), opts);
  EXPECT_TRUE(light.is_fallback());
  EXPECT_NE(light.kind(), MeshKind::Reconstructed);
  EXPECT_NE(light.mesh_report().find("fallback"), std::string::npos) << light.mesh_report();
  // Still a usable closed light: every ray from the stage hits it, with the walls' radiance.
  std::vector<double> err;
  for (const Vec3& d : fibonacci_directions(500)) {
    Vec3 x(30, -40, 0);
    Rgb L = light.Li(x, d);
    ASSERT_TRUE(std::isfinite(L.r) && std::isfinite(L.g) && std::isfinite(L.b));
    ASSERT_GT(light.depth(d), 0);
    float truth = luminance(room.radiance(x, d));
    if (truth < 10) err.push_back(std::abs(luminance(L) - truth) / truth);  // not a light
  }
  std::sort(err.begin(), err.end());
  EXPECT_LT(err[err.size() / 2], 0.05);

  // `build` reports the fallback and still writes a complete field.
  testing::TempDir tmp;
  std::vector<Vec3> pos;
  for (const auto& p : cap.probes) pos.push_back(p.position);
  auto manifest = testing::write_analytic_capture(tmp.path(), pos, 128, 64,
                                                  [&](const Vec3& p, const Vec3& d) { return room.radiance(p, d); });
  auto r = testing::run_cli({"build", manifest.string(), "-o", (tmp / "plain.pfield").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("indirect    fallback"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("indirect part: fallback"), std::string::npos) << r.err;
}

// The featured probes of a 9x9 grid: all of them up to the limit; beyond it, the limit's count of
// distinct probes in ascending order, the corners among them (the longest baselines), and no probe
// farther from a featured one than 1.5 grid steps.
TEST(IndirectStereo, FeaturedProbesSpreadOverTheCapture) {
  Manifest m = grid_manifest(9, 250, "p");
  Capture cap;
  for (const auto& e : m.probes) cap.probes.push_back(Probe{e.id, e.position, {}, {}, false});
  EXPECT_EQ(featured_probes(cap, 0).size(), 81u);
  EXPECT_EQ(featured_probes(cap, 81).size(), 81u);
  const std::vector<int> f = featured_probes(cap, 25);
  ASSERT_EQ(f.size(), 25u);
  EXPECT_TRUE(std::is_sorted(f.begin(), f.end()));
  EXPECT_EQ(std::adjacent_find(f.begin(), f.end()), f.end());
  for (int corner : {0, 8, 72, 80}) EXPECT_TRUE(std::binary_search(f.begin(), f.end(), corner)) << corner;
  double worst = 0;
  for (const Probe& p : cap.probes) {
    double nearest = INFINITY;
    for (int i : f) nearest = std::min(nearest, length(p.position - cap.probes[i].position));
    worst = std::max(worst, nearest);
  }
  EXPECT_LE(worst, 1.5 * 500.0 / 8) << "a probe 1.5 grid steps from every featured one";
  EXPECT_EQ(featured_probes(cap, 25), f);
}

// With a limit below the probe count only that many probes are featurised, and the mesh is still
// reconstructed; the texture reads every probe either way.
TEST(IndirectStereo, BuildFeaturesOnlyTheFeaturedProbes) {
  SyntheticRoom room;
  const Capture cap = room_capture(room, 5, 250, 128, 64);
  const PixelMasks masks = threshold_masks(cap, 50.0);
  IndirectOptions opts;
  opts.progress = false;
  opts.max_feature_probes = 0;
  const IndirectLight all = build_indirect(cap, masks, opts);
  opts.max_feature_probes = 9;
  const IndirectLight nine = build_indirect(cap, masks, opts);
  EXPECT_EQ(nine.kind(), MeshKind::Reconstructed) << nine.mesh_report();
  EXPECT_LT(nine.report.stereo.features, all.report.stereo.features * 9 / 25 + all.report.stereo.features / 10);
  EXPECT_GT(nine.report.stereo.features, all.report.stereo.features * 9 / 25 - all.report.stereo.features / 10);
  EXPECT_LT(nine.report.stereo.pairs, all.report.stereo.pairs);
  EXPECT_NEAR(nine.report.texture.mean_samples, all.report.texture.mean_samples, 0.5);
}

// The packet query answers each ray as the single one does: segments from points over the stage to
// points of the L-shaped room's mesh and beyond it, packets of every size, and a ray with a
// non-finite origin (never occluded).
TEST(MeshTracer, Occluded16AnswersAsOccludedDoes) {
  SyntheticRoom room;
  const auto dirs = fibonacci_directions(2000);
  TriMesh m;
  for (const auto& d : dirs) m.vertices.push_back(d * room.trace(Vec3(), d));
  m.triangles = sphere_delaunay(dirs);
  const MeshTracer tracer(m);
  Rng rng(7, 1);
  size_t blocked = 0, total = 0, wrong = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + trial % 16;
    Vec3 o[16], d[16];
    double tf[16];
    for (int i = 0; i < n; ++i) {
      o[i] = Vec3(600 * rng.uniform() - 300, 600 * rng.uniform() - 300, 300 * rng.uniform() - 150);
      // Half the segments end beyond the mesh (blocked where they leave it), half on it.
      const double beyond = i % 2 ? 1.5 : 1.0;
      const Vec3 target = m.vertices[static_cast<size_t>(rng.uniform() * (m.vertices.size() - 1))] * beyond;
      const double len = length(target - o[i]);
      d[i] = (target - o[i]) / len;
      tf[i] = len * (1 - 1e-3);
    }
    if (trial % 50 == 0) o[0] = Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
    bool got[16];
    tracer.occluded16(o, d, tf, n, got);
    for (int i = 0; i < n; ++i) {
      const bool want = tracer.occluded(o[i], d[i], 0, tf[i]);
      wrong += got[i] != want;
      blocked += want, ++total;
    }
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(blocked, total / 3) << "the segments beyond the mesh are blocked";
  EXPECT_LT(blocked, total) << "most reach their point";
}

// An IndirectLight over the exact L-shaped room (star-shaped mesh, non-convex) with a procedural
// texture, for the sampling and format tests (no stereo needed).
IndirectLight exact_room_light(int tw = 64, int th = 32) {
  SyntheticRoom room;
  auto dirs = fibonacci_directions(3000);
  TriMesh m;
  Vec3 c(0, 0, 0);
  for (const auto& d : dirs) m.vertices.push_back(c + d * room.trace(c, d));
  m.triangles = sphere_delaunay(dirs);
  std::vector<uint32_t> texels(size_t(tw) * th);
  SphereMap map(Projection::Equirect, tw, th);
  for (int r = 0; r < th; ++r)
    for (int col = 0; col < tw; ++col) {
      Vec3 d = map.pixel_direction(col, r);
      float v = 0.2f + 0.8f * static_cast<float>(std::pow(std::max(0.0, d.z), 4)) + 0.3f * (((col / 4 + r / 4) % 2) ? 1.f : 0.f);
      texels[size_t(r) * tw + col] = encode_rgb9e5(Rgb(v, 0.8f * v, 0.6f * v));
    }
  return IndirectLight(std::move(m), c, MeshKind::Reconstructed, "exact test room", tw, th, std::move(texels), 0.5);
}

// Chi-square goodness of fit of Sample against Pdf over equal-solid-angle bins (Wilson-Hilferty
// approximation of the chi-square quantile at p = 1e-4).
void chi_square_check(const IlluminationField& f, const Vec3& x, const Vec3& n) {
  const int NT = 24, NP = 48;
  const int N = 300000;
  std::vector<double> observed(NT * NP, 0), expected(NT * NP, 0);
  auto bin_of = [&](const Vec3& w) {
    int it = std::clamp(static_cast<int>((1 - w.z) / 2 * NT), 0, NT - 1);
    double phi = std::atan2(w.y, w.x) + kPi;
    int ip = std::clamp(static_cast<int>(phi / (2 * kPi) * NP), 0, NP - 1);
    return it * NP + ip;
  };
  Rng rng(7, 11);
  int valid = 0;
  for (int i = 0; i < N; ++i) {
    auto s = f.Sample(x, n, uniform2(rng));
    if (!s) continue;
    ++valid;
    ASSERT_NEAR(s->pdf, f.Pdf(x, n, s->w), 1e-6 * s->pdf);
    observed[bin_of(s->w)] += 1;
  }
  const int SUB = 6;
  double total = 0;
  for (int it = 0; it < NT; ++it)
    for (int ip = 0; ip < NP; ++ip) {
      double acc = 0;
      for (int a = 0; a < SUB; ++a)
        for (int b = 0; b < SUB; ++b) {
          double z = 1 - 2 * (it + (a + 0.5) / SUB) / NT;
          double phi = 2 * kPi * (ip + (b + 0.5) / SUB) / NP - kPi;
          double r = std::sqrt(std::max(0.0, 1 - z * z));
          acc += f.Pdf(x, n, Vec3(r * std::cos(phi), r * std::sin(phi), z));
        }
      double e = acc / (SUB * SUB) * (4 * kPi / (NT * NP));
      expected[it * NP + ip] = e * N;
      total += e;
    }
  EXPECT_NEAR(total, 1.0, 0.02) << "Pdf does not integrate to one";
  EXPECT_NEAR(static_cast<double>(valid) / N, 1.0, 0.02);
  auto chi = testing::chi_square(observed, expected);
  EXPECT_LT(chi.z, 3.719) << "chi2 " << chi.chi2 << " dof " << chi.dof;  // p = 1e-4
}

TEST(IndirectSampling, SampleMatchesPdfChiSquare) {
  IndirectLight light = exact_room_light();
  // A point whose rays towards the wing leave the mesh and re-enter it (three crossings).
  chi_square_check(light, Vec3(600, 400, 100), Vec3(0, 0, 0));
  chi_square_check(light, Vec3(600, 400, 100), normalize(Vec3(-0.3, 0.2, 1)));
  chi_square_check(light, Vec3(-100, 50, -150), Vec3(0, 0, 1));
}

TEST(IndirectFormat, RoundTripAndCorruptPayloads) {
  IndirectLight light = exact_room_light(32, 16);
  auto bytes = light.serialise();
  IndirectLight back = IndirectLight::deserialise(bytes);
  EXPECT_EQ(back.mesh().vertices.size(), light.mesh().vertices.size());
  EXPECT_EQ(back.mesh().triangles, light.mesh().triangles);
  EXPECT_EQ(back.mesh_report(), light.mesh_report());
  Rng rng(3, 4);
  for (int i = 0; i < 2000; ++i) {
    const double uz = rng.uniform();  // z, then y and x (core/rng.h: uniform2)
    const Vec2 u = uniform2(rng);
    Vec3 x(u.x * 400 - 200, u.y * 400 - 200, uz * 200 - 100);
    Vec3 w = sample_uniform_sphere(uniform2(rng));
    Rgb a = light.Li(x, w), b = back.Li(x, w);
    // Vertices are stored as float: the hit moves by float rounding only.
    ASSERT_NEAR(a.r, b.r, 1e-3 * (1 + a.r));
    ASSERT_NEAR(light.Pdf(x, Vec3(), w), back.Pdf(x, Vec3(), w), 1e-3 * (1 + light.Pdf(x, Vec3(), w)));
  }
  EXPECT_EQ(back.serialise(), bytes);
  // Truncated, bad magic, out-of-range triangle index, absurd counts: clear errors.
  auto expect_error = [](std::vector<uint8_t> b, const std::string& what) {
    try {
      IndirectLight::deserialise(b, "test.pfield: chunk INDR");
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("test.pfield"), std::string::npos) << e.what();
    }
  };
  expect_error(std::vector<uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2), "truncated");
  expect_error(std::vector<uint8_t>(bytes.begin(), bytes.begin() + 10), "header cut");
  auto bad = bytes;
  bad[0] = 'X';
  expect_error(bad, "magic");
  bad = bytes;
  // First triangle index sits after the header (4+4+4+24+8+4*5), the report and the vertices.
  size_t tri0 = 4 + 4 + 4 + 24 + 8 + 20 + light.mesh_report().size() + light.mesh().vertices.size() * 12;
  uint32_t huge = 0xFFFFFF00u;
  std::memcpy(bad.data() + tri0, &huge, 4);
  expect_error(bad, "index");
  bad = bytes;
  uint32_t many = 0x7FFFFFFFu;
  std::memcpy(bad.data() + 4 + 4 + 4 + 24 + 8, &many, 4);  // vertex count
  expect_error(bad, "counts");
  // A centre finite as a double but not as a float (Embree aborted on the query ray: found by the
  // pfield fuzz target), and a vertex beyond the coordinate bound.
  bad = bytes;
  const double far = 1e300;
  std::memcpy(bad.data() + 4 + 4 + 4, &far, 8);  // centre x
  expect_error(bad, "centre beyond a float");
  bad = bytes;
  const float big = 3e38f;
  std::memcpy(bad.data() + 4 + 4 + 4 + 24 + 8 + 20 + light.mesh_report().size(), &big, 4);  // vertex 0 x
  expect_error(bad, "vertex beyond the bound");
}

// The pfield fuzz target's input of 2026-12-20 (checksum repaired): an INDR mesh with ~30 subnormal
// vertex coordinates made Debian's Embree abort in its spatial-split builder (an assertion: the
// builder runs with denormals flushed to zero). A mesh of it now loads and writes.
TEST(IndirectCli, MeshWithSubnormalVerticesDoesNotAbort) {
  testing::TempDir tmp;
  const auto file = std::filesystem::path(PROBEFIELD_SOURCE_DIR) / "src/indirect/testdata/subnormal_vertices.pfield";
  ASSERT_TRUE(std::filesystem::exists(file)) << file;
  auto r = testing::run_cli({"mesh", file.string(), "-o", (tmp / "m.ply").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(tmp / "m.ply"));
}

TEST(IndirectCli, BuildWritesMeshAndNoIndirectSkipsIt) {
  testing::TempDir tmp;
  SyntheticRoom room;
  Manifest grid = grid_manifest(4, 250, "p");
  std::vector<Vec3> pos;
  for (const auto& e : grid.probes) pos.push_back(e.position);
  auto manifest = testing::write_analytic_capture(tmp.path(), pos, 256, 128,
                                                  [&](const Vec3& p, const Vec3& d) { return room.radiance(p, d); });
  auto field = (tmp / "room.pfield").string();
  auto r = testing::run_cli({"build", manifest.string(), "-o", field});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("indirect    reconstructed mesh"), std::string::npos) << r.out;
  r = testing::run_cli({"mesh", field, "-o", (tmp / "room.ply").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream ply(tmp / "room.ply", std::ios::binary);
  std::string head(1000, '\0');
  ply.read(head.data(), 1000);
  EXPECT_EQ(head.rfind("ply\nformat binary_little_endian 1.0", 0), 0u);
  EXPECT_NE(head.find("element vertex"), std::string::npos);
  r = testing::run_cli({"mesh", field, "-o", (tmp / "room.obj").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(tmp / "room.exr"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "room.mtl"));
  r = testing::run_cli({"mesh", field, "-o", (tmp / "room.stl").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(tmp / "room.stl"));

  auto plain = (tmp / "plain.pfield").string();
  r = testing::run_cli({"build", manifest.string(), "-o", plain, "--no-indirect"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::run_cli({"mesh", plain, "-o", (tmp / "plain.ply").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no indirect part"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "plain.ply"));
}

}  // namespace
}  // namespace pf

#include "render/scene.h"
#include "render/scene_registry.h"
#include "render/simulate.h"
#include "segment/split.h"

namespace pf {
namespace {

// A path-traced capture of a scene (gridxgrid probes over the stage, 256x128, 4 held-out probes)
// and the indirect part built from it.
struct RenderedIndirect {
  testing::TempDir tmp;
  render::SimulateResult sim;
  std::shared_ptr<Capture> cap;
  std::unique_ptr<IndirectLight> ind;
  RenderedIndirect(const render::Scene& scene, int grid, int spp, uint32_t seed) {
    render::SimulateOptions so;
    so.out_dir = tmp.path();
    so.grid_nx = so.grid_ny = grid;
    so.width = 256, so.height_px = 128;
    so.spp = spp;
    so.heldout = 4;
    so.seed = seed;
    sim = render::simulate_capture(scene, so);
    cap = std::make_shared<Capture>(load_capture(sim.manifest));
    SplitResult split = split_direct_indirect(*cap);
    IndirectOptions opts;
    opts.progress = false;
    ind = std::make_unique<IndirectLight>(build_indirect(*cap, split.masks, opts));
  }
  // Held-out indirect error of the built part and of the uniform field.
  std::pair<double, double> heldout_errors() const {
    Manifest held = load_manifest(sim.heldout, ManifestKind::Positions);
    std::vector<Vec3> pos;
    std::vector<Image> truth;
    for (const auto& p : held.probes) pos.push_back(p.position), truth.push_back(read_image(p.image));
    UniformLightField uniform(cap);
    return {heldout_indirect(*ind, pos, truth, cap->map), heldout_indirect(uniform, pos, truth, cap->map)};
  }
};

// Path-traced (render/simulate) room with furniture: checker walls, floor and ceiling of different
// cell sizes, a checkered cabinet standing on the floor beside the stage, one ceiling light. Masks
// come from the energy-histogram split.
TEST(IndirectRendered, RoomWithFurnitureReconstructedAndBeatsUniform) {
  render::Scene scene;
  scene.add_room(Vec3(-1000, -800, -300), Vec3(1000, 900, 1400),
                 render::Material::checkered(Rgb(0.15f, 0.15f, 0.12f), Rgb(0.7f, 0.65f, 0.6f), 170),
                 render::Material::checkered(Rgb(0.5f, 0.5f, 0.5f), Rgb(0.85f, 0.85f, 0.8f), 230),
                 std::array<render::Material, 4>{
                     render::Material::checkered(Rgb(0.1f, 0.3f, 0.1f), Rgb(0.7f, 0.8f, 0.6f), 130),
                     render::Material::checkered(Rgb(0.4f, 0.1f, 0.1f), Rgb(0.8f, 0.6f, 0.5f), 150),
                     render::Material::checkered(Rgb(0.1f, 0.1f, 0.4f), Rgb(0.6f, 0.7f, 0.8f), 190),
                     render::Material::checkered(Rgb(0.3f, 0.3f, 0.1f), Rgb(0.8f, 0.8f, 0.5f), 110)});
  scene.add_box(Vec3(350, -700, -300), Vec3(800, -380, -60),
                render::Material::checkered(Rgb(0.2f, 0.1f, 0.05f), Rgb(0.8f, 0.6f, 0.4f), 70), "cabinet");
  render::Material light;
  light.emission = Rgb(40.f);
  scene.add_rect(Vec3(0, 0, 1390), Vec3(200, 0, 0), Vec3(0, -200, 0), light, "light");
  scene.commit();
  RenderedIndirect r(scene, 4, 8, 5);
  const IndirectLight& ind = *r.ind;
  EXPECT_EQ(ind.kind(), MeshKind::Reconstructed) << ind.mesh_report();
  std::vector<double> e;
  for (const Vec3& d : fibonacci_directions(4000)) {
    auto hit = scene.intersect(render::Ray{ind.centre(), d});
    ASSERT_TRUE(hit.has_value());
    e.push_back(std::abs(ind.depth(d) - hit->t) / hit->t);
  }
  std::sort(e.begin(), e.end());
  std::printf("rendered room: %s; radial error median %.4f p90 %.4f\n", ind.mesh_report().c_str(), e[e.size() / 2],
              e[size_t(0.9 * (e.size() - 1))]);
  EXPECT_LT(e[e.size() / 2], 0.02);
  EXPECT_LT(e[size_t(0.9 * (e.size() - 1))], 0.10);
  auto [e_ind, e_uni] = r.heldout_errors();
  std::printf("rendered room held-out indirect error: indirect %.4f uniform %.4f\n", e_ind, e_uni);
  EXPECT_LT(e_ind, e_uni);
}

// Issue 11's outside_lights finding, on a scene made for it (builtin:plain_dado): the walls are
// plain below 250 mm, so no stereo point lies below the capture plane and the box's floor face
// starts at the capture volume, 3.5 mm under the probes, 96 mm above the plain floor. The sweep of
// main at aaf7bbe tried offsets relative to that distance (all of them at the face itself) and left
// the floor there: measured 2026-12-20, floor radial error 0.965, held-out indirect error 0.748
// against the uniform field's 0.115 (outside_lights at 512x256: 0.75 against 0.04). With the sweep
// over the whole admissible range: 0.009 and 0.086.
TEST(IndirectRendered, PlainFloorUnderTheStageIsPlacedByTheSweep) {
  render::Scene scene;
  const auto& b = *render::find_builtin_scene("plain_dado");
  b.build(&scene);
  scene.commit();
  RenderedIndirect r(scene, 5, 4, 3);
  const IndirectLight& ind = *r.ind;
  ASSERT_EQ(ind.kind(), MeshKind::Reconstructed) << ind.mesh_report();
  // The floor: every direction more than 17 degrees below the horizon meets it inside the room.
  std::vector<double> e;
  for (const Vec3& d : fibonacci_directions(4000)) {
    if (d.z > -0.3) continue;
    auto hit = scene.intersect(render::Ray{ind.centre(), d});
    ASSERT_TRUE(hit.has_value());
    e.push_back(std::abs(ind.depth(d) - hit->t) / hit->t);
  }
  std::sort(e.begin(), e.end());
  const double med = e[e.size() / 2];
  auto [e_ind, e_uni] = r.heldout_errors();
  std::printf("plain floor: %s; floor radial error median %.4f; held-out indirect error %.4f, uniform %.4f\n",
              ind.mesh_report().c_str(), med, e_ind, e_uni);
  EXPECT_LT(med, 0.05);
  EXPECT_LT(e_ind, e_uni);
}

}  // namespace
}  // namespace pf

#include <tbb/global_control.h>

namespace pf {
namespace {

TEST(IndirectRoom, SameBytesWhateverTheThreadCount) {
  SyntheticRoom room;
  Capture cap = room_capture(room, 3, 250, 256, 128);
  auto masks = threshold_masks(cap, 50.0);
  IndirectOptions opts;
  opts.progress = false;
  std::vector<uint8_t> one, two;  // one thread, then four
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    one = build_indirect(cap, masks, opts).serialise();
  }
  EXPECT_GT(testing::run_on_threads(4, [&] { two = build_indirect(cap, masks, opts).serialise(); }), 1)
      << "the second build was not parallel";
  EXPECT_EQ(one, two);
}

// The tone curve's two percentiles are the 0.5% and 99.5% order statistics of every 7th indirect
// pixel's log luminance (offset by the probe's index), as sorting them all gives, both on a textured
// room (the ranks' bins hold many values) and on a capture of one value (a bin of equal values).
TEST(IndirectFeatures, ToneCurveIsTheSortedSamplesPercentiles) {
  auto sorted_curve = [](const Capture& cap, const PixelMasks& masks) {
    std::vector<double> logs;
    for (size_t i = 0; i < cap.probes.size(); ++i)
      for (size_t k = i % 7; k < cap.probes[i].image.size(); k += 7) {
        if (!masks[i].empty() && masks[i][k]) continue;
        const double y = luminance(cap.probes[i].image[k]);
        if (y > 0) logs.push_back(std::log(y));
      }
    std::sort(logs.begin(), logs.end());
    return std::make_pair(logs[size_t(0.005 * (logs.size() - 1))], logs[size_t(0.995 * (logs.size() - 1))]);
  };
  SyntheticRoom room;
  const Capture clean = room_capture(room, 3, 250, 128, 64);
  // 1% noise, so that neighbouring ranks hold different values (a flat tile repeats one).
  std::vector<Image> noisy;
  Rng rng(11, 5);
  for (const Probe& p : clean.probes) {
    noisy.push_back(p.image.to_image());
    for (auto& px : noisy.back().pixels) px = px * static_cast<float>(1 + 0.01 * (rng.uniform() - 0.5));
  }
  const Capture cap = make_capture(clean.manifest, std::move(noisy));
  const PixelMasks masks = threshold_masks(cap, 50.0);
  const ToneCurve t = fit_tone_curve(cap, masks);
  const auto [lo, hi] = sorted_curve(cap, masks);
  EXPECT_EQ(t.log_lo, lo);
  EXPECT_EQ(t.log_hi, hi);
  EXPECT_GT(t.log_hi - t.log_lo, 1.0);
  Manifest m = grid_manifest(2, 100, "p");
  std::vector<Image> flat(m.probes.size(), Image(16, 8));
  for (auto& img : flat)
    for (auto& px : img.pixels) px = Rgb(0.25f);
  const Capture one_value = make_capture(m, std::move(flat));
  const ToneCurve f = fit_tone_curve(one_value, {});
  EXPECT_EQ(f.log_lo, std::log(double(luminance(Rgb(0.25f)))));
  EXPECT_EQ(f.log_hi, f.log_lo + 1e-3);  // the curve's minimum width
}

// The dilation is the (2r+1)^2 box maximum, columns wrapped for equirect and cut otherwise, rows cut:
// against that definition evaluated pixel by pixel, on sparse random masks with pixels on every border.
TEST(IndirectFeatures, DilatedMaskIsTheBoxMaximum) {
  const int W = 37, H = 19;
  Rng rng(7, 3);
  PixelMask mask(size_t(W) * H, false);
  for (size_t k = 0; k < mask.size(); ++k) mask[k] = rng.uniform() < 0.03;
  for (int x : {0, W - 1}) mask[size_t(H / 2) * W + x] = true;
  for (int y : {0, H - 1}) mask[size_t(y) * W + W / 3] = true;
  for (bool wrap : {true, false})
    for (int r : {0, 1, 2, 3}) {
      const PixelMask got = dilate_mask(mask, W, H, r, wrap);
      int set = 0;
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          bool want = false;
          for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) {
              const int yy = y + dy;
              int xx = x + dx;
              if (wrap) xx = ((xx % W) + W) % W;
              if (yy >= 0 && yy < H && xx >= 0 && xx < W) want = want || mask[size_t(yy) * W + xx];
            }
          ASSERT_EQ(got[size_t(y) * W + x], want) << "wrap " << wrap << " r " << r << " at " << x << "," << y;
          set += want;
        }
      if (r > 0) {
        EXPECT_GT(set, 3 * r * 20);  // the boxes really grew
      }
    }
}

// Faces stop at 384 pixels (features.cpp, kMaxFaceSize), and a probe more than twice that wide is
// area-reduced first: a 2048-wide probe is featurised as its 2x2 box average at 1024 wide (reduced
// after the tone curve, not before: nearly the same image), so most of that average's features are
// found at the same directions (a reduced probe sampled with the full-size probe's coordinates would
// put them elsewhere).
TEST(IndirectFeatures, LargeProbeFindsTheFeaturesOfItsReducedSize) {
  SyntheticRoom room;
  auto radiance = [&](const Vec3& p, const Vec3& d) { return room.radiance(p, d); };
  const Vec3 pos(30, -20, 0);
  Capture small = room_capture(room, 2, 250, 1024, 512);
  const ToneCurve tone = fit_tone_curve(small, {});
  Probe big_probe;
  big_probe.image = analytic_probe(pos, 2048, 1024, radiance);
  Image reduced(1024, 512);
  for (int r = 0; r < 512; ++r)
    for (int c = 0; c < 1024; ++c)
      reduced.at(c, r) = (big_probe.image.at(2 * c, 2 * r) + big_probe.image.at(2 * c + 1, 2 * r) +
                          big_probe.image.at(2 * c, 2 * r + 1) + big_probe.image.at(2 * c + 1, 2 * r + 1)) *
                         0.25f;
  Probe small_probe;
  small_probe.image = std::move(reduced);
  const SphereMap big_map(Projection::Equirect, 2048, 1024), small_map(Projection::Equirect, 1024, 512);
  const ProbeFeatures a = detect_features(small_probe, small_map, {}, tone, {});
  const ProbeFeatures b = detect_features(big_probe, big_map, {}, tone, {});
  ASSERT_GT(a.size(), 100u);
  size_t matched = 0;
  const double cos_tol = std::cos(0.25 * kPi / 180);
  for (const Vec3& d : a.dirs)
    for (const Vec3& e : b.dirs)
      if (dot(d, e) > cos_tol) {
        ++matched;
        break;
      }
  std::printf("features: %zu at 1024 wide, %zu at 2048 wide, %zu of the first within 0.25 deg of the second\n",
              a.size(), b.size(), matched);
  EXPECT_GT(matched, a.size() * 8 / 10);
  EXPECT_GT(b.size(), a.size() * 8 / 10);
  EXPECT_LT(b.size(), a.size() * 12 / 10);
}

TEST(IndirectRoom, OneProbeCaptureIsASphereAroundIt) {
  SyntheticRoom room;
  Capture cap = room_capture(room, 2, 0.5, 64, 32);  // 4 probes 1 unit apart: no usable parallax
  IndirectOptions opts;
  opts.progress = false;
  IndirectLight light = build_indirect(cap, threshold_masks(cap, 50.0), opts);
  EXPECT_EQ(light.kind(), MeshKind::FallbackSphere) << light.mesh_report();
  EXPECT_NE(light.mesh_report().find("fallback sphere"), std::string::npos);
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {

// Where a ray from x along w leaves the mesh (brute force over every triangle, Moller-Trumbore):
// the nearest crossing whose outward normal (away from the star centre) points along w.
std::optional<Vec3> brute_force_exit(const TriMesh& m, const Vec3& centre, const Vec3& x, const Vec3& w) {
  double best = INFINITY;
  for (const auto& t : m.triangles) {
    const Vec3 a = m.vertices[t[0]], e1 = m.vertices[t[1]] - a, e2 = m.vertices[t[2]] - a;
    Vec3 n = cross(e1, e2);
    if (dot(n, (a + m.vertices[t[1]] + m.vertices[t[2]]) * (1.0 / 3) - centre) < 0) n = -n;
    if (dot(n, w) < 0) continue;  // entering: the back of the surface, seen from outside
    const Vec3 p = cross(w, e2);
    const double det = dot(e1, p);
    if (std::abs(det) < 1e-12) continue;
    const Vec3 s = x - a;
    const double u = dot(s, p) / det, q_v = dot(w, cross(s, e1)) / det;
    const double tt = dot(e2, cross(s, e1)) / det;
    if (u >= 0 && q_v >= 0 && u + q_v <= 1 && tt > 0) best = std::min(best, tt);
  }
  if (best == INFINITY) return std::nullopt;
  return x + w * best;
}

// A virtual ground a hair below the reconstructed floor must see the room, not the floor's back:
// the texture where the ray leaves the mesh on the far side, as seen from the texture's centre.
TEST(IndirectSampling, PointsJustOutsideTheMeshSeeTheRoom) {
  IndirectLight light = exact_room_light();
  const SphereMap tex_map(Projection::Equirect, light.texture().width, light.texture().height);
  Rng rng(5, 6);
  std::vector<Vec3> xs, ws;
  for (int i = 0; i < 200; ++i) {
    Vec3 w = sample_cosine_hemisphere(uniform2(rng));
    const Vec2 u = uniform2(rng);
    Vec3 above(-100 + u.x * 200, -100 + u.y * 200, -299);
    Vec3 below = above - Vec3(0, 0, 3);  // floor at z = -300 (3 mm moves grazing hits by a texel)
    Rgb a = light.Li(above, w), b = light.Li(below, w);
    EXPECT_NEAR(a.g, b.g, 0.1 * (a.g + 1e-3)) << "w " << w.x << " " << w.y << " " << w.z;
    auto exit = brute_force_exit(light.mesh(), light.centre(), below, w);
    ASSERT_TRUE(exit) << "no exit for w " << w.x << " " << w.y << " " << w.z;
    Rgb want = tex_map.lookup(light.texture(), normalize(*exit - light.centre()));
    // Li's lookup is float with polynomial atan2: a small fraction of a texel off the double one.
    EXPECT_NEAR(b.r, want.r, 2e-3 * want.r) << "w " << w.x << " " << w.y << " " << w.z;
    EXPECT_NEAR(b.g, want.g, 2e-3 * want.g) << "w " << w.x << " " << w.y << " " << w.z;
    xs.push_back(below), ws.push_back(w);
  }
  std::vector<Rgb> out(xs.size());
  light.Li(xs, ws, out);  // the packet path agrees with the single-ray one
  for (size_t i = 0; i < xs.size(); ++i) EXPECT_EQ(out[i], light.Li(xs[i], ws[i]));
}

}  // namespace
}  // namespace pf
