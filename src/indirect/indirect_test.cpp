#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "capture/capture.h"
#include "core/rng.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/probe_fields.h"
#include "indirect/bounding_mesh.h"
#include "indirect/indirect_light.h"
#include "indirect/synthetic_room.h"
#include "io/image_io.h"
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
    if (std::getenv("PF_DEBUG_RADIAL") && e.back() > 0.05) {
      Vec3 q = light.centre() + d * truth;
      std::printf("bad %.3f dir (%.2f %.2f %.2f) truth (%.0f %.0f %.0f) got %.0f vs %.0f\n", e.back(), d.x, d.y, d.z, q.x, q.y, q.z, got, truth);
    }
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
  if (std::getenv("PF_DEBUG_RADIAL")) {
    SyntheticRoom box;
    box.a_lo = Vec3(-1200, -1200, -100), box.a_hi = Vec3(1200, 1200, 1800);
    box.b_lo = box.b_hi = Vec3(5000, 5000, 5000);
    RadialError re = radial_error(light, box);
    std::printf("radial error vs the room box: median %.4f p90 %.4f\n", re.median, re.p90);
    write_mesh(light, "/tmp/two_lights_sparse.ply");
    auto tone = fit_tone_curve(*cap, masks);
    std::vector<ProbeFeatures> feats;
    for (size_t i = 0; i < cap->probes.size(); ++i)
      feats.push_back(detect_features(cap->probes[i], cap->map, dilate_mask(masks[i], 256, 128, 1, true), tone, opts.features));
    auto sp = triangulate_features(*cap, feats, opts.match);
    int bad = 0, good = 0;
    std::map<std::string, int> regions;
    std::vector<int> ratio_hist(60, 0);
    std::vector<int> hist_bad(60, 0), hist_good(60, 0);
    for (size_t k = 0; k < sp.points.size(); ++k) {
      Vec3 p = sp.points[k];
      SyntheticRoom box;
      box.a_lo = Vec3(-1200, -1200, -100), box.a_hi = Vec3(1200, 1200, 1800);
      box.b_lo = box.b_hi = Vec3(5000, 5000, 5000);
      Vec3 d = normalize(p - light.centre());
      double tr = box.trace(light.centre(), d), got = length(p - light.centre());
      bool near_surface = std::abs(got / tr - 1) < 0.03;
      (near_surface ? hist_good : hist_bad)[std::min(59, sp.views[k])]++;
      (near_surface ? good : bad)++;
      const char* region = p.z < -150 ? "below" : p.z > 1850 ? "above" : (std::abs(p.x) > 1250 || std::abs(p.y) > 1250) ? "outside" : "inside";
      if (!near_surface) regions[region]++;
      if (!near_surface) ratio_hist[std::clamp(static_cast<int>(got / tr * 20), 0, 59)]++;
      if (!near_surface && bad % 20 == 0) std::printf("badpt (%.0f %.0f %.0f) views %d\n", p.x, p.y, p.z, sp.views[k]);
    }
    std::printf("points near the room's surfaces %d, elsewhere %d\n", good, bad);
    for (auto& [k, v] : regions) std::printf("  bad %s: %d\n", k.c_str(), v);
    for (int k = 0; k < 60; ++k) if (ratio_hist[k]) std::printf("  ratio %.2f: %d\n", k / 20.0, ratio_hist[k]);
    for (int v = 0; v < 20; ++v) std::printf("views %d: good %d bad %d\n", v, hist_good[v], hist_bad[v]);
    write_exr("/tmp/two_lights_tex.exr", light.texture());
    write_exr("/tmp/h0_pred.exr", predict_probe(light, pos[0], cap->map));
    write_exr("/tmp/h0_uni.exr", predict_probe(uniform, pos[0], cap->map));
    write_exr("/tmp/h0_true.exr", truth[0]);
    for (size_t i = 0; i < pos.size(); ++i) {
      auto e1 = probe_errors(predict_probe(light, pos[i], cap->map), truth[i], cap->map);
      auto e2 = probe_errors(predict_probe(uniform, pos[i], cap->map), truth[i], cap->map);
      std::printf("  %s: indirect %.4f uniform %.4f\n", held.probes[i].id.c_str(), e1.indirect, e2.indirect);
    }
  }
  EXPECT_LT(e_ind, e_uni);
}

}  // namespace
}  // namespace pf
