// Direct illumination: split, clustering on virtual planes, sample-ray structure, resampling, the
// .pfield file and the non-uniform field, on analytic captures and on two_lights.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <fstream>
#include <nlohmann/json.hpp>

#include "capture/capture.h"
#include "direct/direct_rays.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/delaunay.h"
#include "direct/direct_builder.h"
#include "direct/hull_filter.h"
#include "eval/evaluate.h"
#include "eval/metrics.h"
#include "eval/probe_prediction.h"
#include "field/field_factory.h"
#include "field/nonuniform_field.h"
#include "field/probe_fields.h"
#include "segment/fill.h"
#include "testing/testing.h"

namespace pf {
namespace {
using testing::TempDir;
namespace fs = std::filesystem;

struct SphereLight {
  Vec3 c;
  double r;
  float L;
};
struct Blocker {  // opaque axis-aligned rectangle at height z: x in [x0, x1], y in [y0, y1]
  double z, x0, x1, y0, y1;
};

bool hits_sphere(const Vec3& o, const Vec3& d, const SphereLight& s, double* t) {
  Vec3 oc = o - s.c;
  double b = dot(oc, d), c = dot(oc, oc) - s.r * s.r, disc = b * b - c;
  if (disc < 0) return false;
  *t = -b - std::sqrt(disc);
  return *t > 0;
}

testing::RadianceFn scene(std::vector<SphereLight> lights, std::vector<Blocker> blockers = {}) {
  return [=](const Vec3& o, const Vec3& d) {
    double tb = INFINITY;
    for (const auto& b : blockers) {
      if (std::abs(d.z) < 1e-12) continue;
      double t = (b.z - o.z) / d.z;
      Vec3 p = o + d * t;
      if (t > 0 && p.x >= b.x0 && p.x <= b.x1 && p.y >= b.y0 && p.y <= b.y1) tb = std::min(tb, t);
    }
    double best = INFINITY;
    float L = 0;
    for (const auto& s : lights) {
      double t;
      if (hits_sphere(o, d, s, &t) && t < best) best = t, L = s.L;
    }
    if (best < tb) return Rgb(L);
    if (tb < INFINITY) return Rgb(0.03f);
    // A soft sky-and-floor environment: smooth, well below the lights.
    float v = static_cast<float>(0.2 + 0.15 * d.z + 0.05 * d.x);
    return Rgb(v, 0.9f * v, 0.8f * v);
  };
}

std::vector<Vec3> grid(int n, double half) {
  std::vector<Vec3> p;
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) p.push_back({-half + 2 * half * ix / (n - 1), -half + 2 * half * iy / (n - 1), 0});
  return p;
}

Capture analytic(const std::vector<Vec3>& pos, int w, int h, const testing::RadianceFn& f) {
  Manifest m;
  std::vector<Image> imgs;
  for (size_t i = 0; i < pos.size(); ++i) {
    ProbeEntry e;
    e.id = std::string(1, 'p').append(std::to_string(i));  // append: GCC 12 warns falsely on "p" + string
    e.position = pos[i];
    m.probes.push_back(e);
    imgs.push_back(testing::analytic_probe(pos[i], w, h, f));
  }
  return make_capture(m, std::move(imgs));
}

DirectBuildOptions quiet() {
  DirectBuildOptions o;
  o.progress = false;
  return o;
}

// Each truth light has exactly one cluster within tol x its distance from the stage centre.
void expect_lights(const DirectLight& d, const std::vector<Vec3>& truth, double tol) {
  ASSERT_EQ(d.clusters().size(), truth.size());
  for (const auto& t : truth) {
    double best = INFINITY;
    for (const auto& c : d.clusters()) best = std::min(best, length(c.position - t));
    EXPECT_LT(best, tol * length(t)) << "light at " << t.x << "," << t.y << "," << t.z;
  }
}

// A light straight above a probe lights pixels of the first row on both sides of the pole: one
// blob (it was two, whose rays missed the light by more than their extent near the pole, so the
// light of builtin:foliage_point fell into two clusters on a quarter grid at 8 spp).
TEST(DirectBlobs, ComponentsJoinAcrossThePole) {
  const int W = 16, H = 8;
  std::vector<uint8_t> mask(W * H, 0);
  mask[2] = mask[2 + W / 2 + 1] = 1;                          // row 0, half a turn (and one) apart
  mask[(H - 1) * W + 15] = mask[(H - 1) * W + 15 - W / 2] = 1;  // last row, across the seam's other side
  mask[3 * W + 5] = 1;                                        // an island in the middle
  std::vector<int> labels;
  EXPECT_EQ(label_components(mask, W, H, true, &labels), 3);
  EXPECT_EQ(labels[2], labels[2 + W / 2 + 1]);
  EXPECT_EQ(labels[(H - 1) * W + 15], labels[(H - 1) * W + 7]);
  // Without wrapping (angular maps) the pole does not exist: five components.
  EXPECT_EQ(label_components(mask, W, H, false, &labels), 5);
  mask[2 + W / 2 + 1] = 0, mask[2 + W / 2 + 2] = 1;           // two apart across the pole: not touching
  EXPECT_EQ(label_components(mask, W, H, true, &labels), 4);
}

TEST(DirectSplit, HistogramThresholdSeparatesLightsFromEnvironment) {
  auto cap = analytic(grid(4, 200), 128, 64, scene({{{0, 0, 400}, 40, 500}}));
  SplitResult s = split_direct_indirect(cap);
  ASSERT_TRUE(s.has_direct);
  EXPECT_GT(s.threshold, 0.45);   // above the brightest environment pixel
  EXPECT_LT(s.threshold, 500.0);  // below the light
  EXPECT_GT(s.direct_pixels, 16);
  SplitOptions o;
  o.threshold = 1e4;
  EXPECT_FALSE(split_direct_indirect(cap, o).has_direct);
}

TEST(DirectSplit, OvercastCaptureHasNoDirectLight) {
  auto cap = analytic(grid(3, 200), 128, 64, scene({}));
  auto b = build_direct(cap, quiet());
  EXPECT_FALSE(b.split.has_direct);
  EXPECT_TRUE(b.direct.empty());
  // The CLI warns and writes the indirect part only; the field renders.
  TempDir tmp;
  auto manifest = testing::write_analytic_capture(tmp.path(), grid(3, 200), 64, 32, scene({}));
  auto r = testing::run_cli({"build", manifest.string(), "-o", (tmp / "o.pfield").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("no direct light"), std::string::npos) << r.err;
  r = testing::run_cli({"lights", (tmp / "o.pfield").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["lights"].size(), 0u);
  r = testing::run_cli({"probe", (tmp / "o.pfield").string(), "--at", "0,0,0", "--size", "32x16", "-o",
                        (tmp / "p.exr").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp / "p.exr"));
}

TEST(DirectSynthetic, LightsAtDifferentHeightsAreFoundAndPlaced) {
  std::vector<SphereLight> lights = {{{-100, 80, 300}, 25, 400}, {{120, -60, 450}, 30, 700}, {{10, 160, 600}, 35, 900}};
  auto cap = analytic(grid(5, 200), 256, 128, scene(lights));
  auto b = build_direct(cap, quiet());
  expect_lights(b.direct, {lights[0].c, lights[1].c, lights[2].c}, 0.01);
  // Power, light by light, from the scene itself: per probe, the 8-connected regions of pixels whose
  // centre ray meets a sphere, with L x pixel solid angle. A region of one light is that light's; a
  // region where two lights touch in one view goes whole to one cluster (docs/direct.md, section 3),
  // so a cluster's power is its light's own regions plus some of those merged regions.
  const auto pos = grid(5, 200);
  const int W = 256, H = 128;
  const SphereMap map(Projection::Equirect, W, H);
  std::vector<double> own(lights.size(), 0.0), cap_own(lights.size(), 0.0), merged;
  for (const Vec3& p : pos) {
    std::vector<int> label(W * H, -1);  // which light a pixel's centre ray meets first
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c) {
        double t, nearest = INFINITY;
        for (size_t k = 0; k < lights.size(); ++k)
          if (hits_sphere(p, map.pixel_direction(c, r), lights[k], &t) && t < nearest) nearest = t, label[r * W + c] = int(k);
      }
    std::vector<bool> seen(W * H, false);
    for (int start = 0; start < W * H; ++start) {
      if (label[start] < 0 || seen[start]) continue;
      std::vector<int> stack{start};
      seen[start] = true;
      std::vector<double> power(lights.size(), 0.0);
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        const int r = i / W, c = i % W;
        power[label[i]] += lights[label[i]].L * map.pixel_solid_angle(c, r);
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = (c + dc + W) % W;  // wraps across the seam
            if (rr < 0 || rr >= H || label[rr * W + cc] < 0 || seen[rr * W + cc]) continue;
            seen[rr * W + cc] = true;
            stack.push_back(rr * W + cc);
          }
      }
      int n = 0;
      for (double e : power) n += e > 0;
      if (n > 1) {
        merged.push_back(std::accumulate(power.begin(), power.end(), 0.0) / pos.size());
        continue;
      }
      for (size_t k = 0; k < lights.size(); ++k) {
        if (power[k] == 0) continue;
        own[k] += power[k] / pos.size();
        const double sn = lights[k].r / length(lights[k].c - p);  // the analytic cap L x 2 pi (1 - cos)
        cap_own[k] += lights[k].L * 2 * kPi * (1 - std::sqrt(1 - sn * sn)) / pos.size();
      }
    }
  }
  ASSERT_LE(merged.size(), 4u);
  double merged_total = 0;
  for (double m : merged) merged_total += m;
  std::printf("merged regions: %zu (%.4f of %.4f)\n", merged.size(), merged_total,
              merged_total + std::accumulate(own.begin(), own.end(), 0.0));
  double cluster_total = 0;
  for (size_t k = 0; k < lights.size(); ++k) {
    const DirectCluster* cl = nullptr;
    for (const auto& c : b.direct.clusters())
      if (!cl || length(c.position - lights[k].c) < length(cl->position - lights[k].c)) cl = &c;
    const double got = luminance(cl->power);
    cluster_total += got;
    bool matches = false;  // own regions plus some subset of the merged ones, up to float sums
    for (unsigned subset = 0; subset < (1u << merged.size()); ++subset) {
      double want = own[k];
      for (size_t j = 0; j < merged.size(); ++j)
        if (subset >> j & 1) want += merged[j];
      matches |= std::abs(got - want) <= 1e-4 * want;
    }
    EXPECT_TRUE(matches) << "light at z = " << lights[k].c.z << ": cluster " << got << ", own regions " << own[k];
    // The pixel grid itself is within 2% of the analytic cap on the same views.
    EXPECT_NEAR(own[k], cap_own[k], 0.02 * cap_own[k]) << "light at z = " << lights[k].c.z;
  }
  EXPECT_NEAR(cluster_total, std::accumulate(own.begin(), own.end(), 0.0) + merged_total, 1e-4 * cluster_total);
}

TEST(DirectSynthetic, OccluderShadowEdgeSurvives) {
  // A light over the stage; an opaque board at z = 200 covering x < 0 casts a hard shadow whose edge
  // on the probe plane runs along x = 0.
  SphereLight light{{0, 0, 400}, 30, 600};
  auto f = scene({light}, {{200, -2000, 0, -2000, 2000}});
  auto cap = std::make_shared<Capture>(analytic(grid(6, 250), 128, 64, f));
  auto b = build_direct(*cap, quiet());
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  EXPECT_LT(length(b.direct.clusters()[0].position - light.c), 0.01 * length(light.c));
  auto icap = std::make_shared<Capture>(indirect_capture(*cap, b.used_masks));
  NonUniformField nu(std::make_shared<DirectLight>(b.direct), std::make_shared<UniformLightField>(icap), 0.5);
  UniformLightField uni(cap);
  SphereMap map(Projection::Equirect, 128, 64);
  double err_nu = 0, err_uni = 0;
  for (double x : {-150.0, -120.0, 100.0, 120.0}) {
    Vec3 p(x, 37, 0);
    Image truth = testing::analytic_probe(p, 128, 64, f);
    auto e1 = probe_errors(predict_probe(nu, p, map), truth, map);
    auto e2 = probe_errors(predict_probe(uni, p, map, Mat3::identity(), {16, 0, false}), truth, map);
    // Shadowed points see no light, lit ones do, as in the truth.
    double direct_nu = 0;
    for (int r = 0; r < 64; ++r)
      for (int c = 0; c < 128; ++c)
        direct_nu += b.direct.Li(p, map.pixel_direction(c, r)).max_component() > 0 ? 1 : 0;
    if (x < 0) EXPECT_EQ(direct_nu, 0) << "light leaks into the shadow at x = " << x;
    else EXPECT_GT(direct_nu, 0) << "light missing at x = " << x;
    if (x > 0) {
      ASSERT_TRUE(e1.direct && e2.direct);
      err_nu += *e1.direct;
      err_uni += *e2.direct;
    }
  }
  EXPECT_LT(err_nu, 0.5 * err_uni);
}

TEST(DirectDecimation, CutsPointsWithBoundedError) {
  // A large bright disc-like light (a flattened sphere seen from below is a disc of constant
  // radiance): its interior points are redundant.
  SphereLight light{{20, -30, 350}, 80, 300};
  auto cap = analytic(grid(4, 200), 128, 64, scene({light}));
  auto full_opt = quiet();
  full_opt.structure.decimation_tolerance = 0;
  auto dec_opt = quiet();
  dec_opt.structure.decimation_tolerance = 0.05;
  auto full = build_direct(cap, full_opt);
  auto dec = build_direct(cap, dec_opt);
  ASSERT_EQ(full.direct.clusters().size(), 1u);
  ASSERT_EQ(dec.direct.clusters().size(), 1u);
  EXPECT_LT(dec.direct.point_count(), 0.8 * full.direct.point_count());
  // Rays from the stage toward the light: decimated vs full resampling.
  Rng rng(7, 7);
  double diff = 0, ref = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vec2 ux = uniform2(rng), uy = uniform2(rng);
    Vec3 x(-200 + 400 * ux.x, -200 + 400 * ux.y, 0);
    Vec3 y = light.c + Vec3(uy.x - 0.5, uy.y - 0.5, 0) * (1.6 * light.r);
    Vec3 w = normalize(y - x);
    double a = luminance(full.direct.Li(x, w)), b = luminance(dec.direct.Li(x, w));
    diff += std::abs(a - b);
    ref += a;
  }
  ASSERT_GT(ref, 0);
  EXPECT_LT(diff / ref, 2 * dec_opt.structure.decimation_tolerance);
}

// A hand-made cluster for the sampling test: a few points with varying samples.
DirectLight toy_light() {
  CapturePlane pl;
  pl.degenerate = false;
  std::vector<Vec2> probes = {{-100, -100}, {100, -100}, {0, 120}};
  DirectCluster c;
  c.height = 300;
  c.points = {{-40, -30}, {50, -20}, {10, 60}, {0, 0}, {-30, 40}, {35, 35}};
  for (size_t v = 0; v < c.points.size(); ++v)
    for (size_t j = 0; j < probes.size(); ++j) c.samples.push_back(Rgb(static_cast<float>(1 + v + 2 * j)));
  c.power = Rgb(3.0f);
  DirectCluster d = c;
  d.height = 500;
  for (auto& p : d.points) p = Vec2(p.x * 0.5 + 120, p.y * 0.5 - 50);
  d.power = Rgb(1.0f);
  return DirectLight(pl, probes, {c, d});
}

TEST(DirectSampling, PdfMatchesSampleChiSquare) {
  DirectLight d = toy_light();
  Vec3 x(10, -20, -50);
  // Bin sampled directions by where they cross each cluster plane is ambiguous; bin on the sphere by
  // (cos theta, phi) over the small cap that holds the lights, and integrate Pdf over each bin.
  const int nb = 24;
  double zmin = 1, phimin = 1e9, phimax = -1e9;
  Rng rng(3, 3);
  const int N = 200000;
  std::vector<Vec3> ws;
  for (int i = 0; i < N; ++i) {
    auto s = d.Sample(x, uniform2(rng));
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->pdf, d.Pdf(x, s->w), 1e-9 * s->pdf);
    ws.push_back(s->w);
    zmin = std::min(zmin, s->w.z);
    double phi = std::atan2(s->w.y, s->w.x);
    phimin = std::min(phimin, phi), phimax = std::max(phimax, phi);
  }
  zmin -= 1e-3, phimin -= 1e-3, phimax += 1e-3;
  std::vector<double> obs(nb * nb, 0), expct(nb * nb, 0);
  for (const auto& w : ws) {
    int a = std::min(nb - 1, static_cast<int>((w.z - zmin) / (1 - zmin) * nb));
    int b = std::min(nb - 1, static_cast<int>((std::atan2(w.y, w.x) - phimin) / (phimax - phimin) * nb));
    obs[a * nb + b] += 1;
  }
  const int sub = 24;
  double total = 0;
  for (int a = 0; a < nb; ++a)
    for (int b = 0; b < nb; ++b) {
      double s = 0;
      for (int i = 0; i < sub; ++i)
        for (int k = 0; k < sub; ++k) {
          double z = zmin + (1 - zmin) * (a + (i + 0.5) / sub) / nb;
          double phi = phimin + (phimax - phimin) * (b + (k + 0.5) / sub) / nb;
          double st = std::sqrt(std::max(0.0, 1 - z * z));
          s += d.Pdf(x, Vec3(st * std::cos(phi), st * std::sin(phi), z));
        }
      // d(solid angle) = dz dphi.
      double cell = (1 - zmin) / nb * (phimax - phimin) / nb;
      expct[a * nb + b] = s / (sub * sub) * cell * N;
      total += expct[a * nb + b];
    }
  EXPECT_NEAR(total / N, 1.0, 0.02);  // the density integrates to one
  auto chi = testing::chi_square(obs, expct);
  ASSERT_GT(chi.dof, 20);
  // Discretisation of the bin integrals along triangle edges adds a little: 5 sigma.
  EXPECT_LT(chi.z, 5.0) << "chi2 " << chi.chi2 << " dof " << chi.dof;
}

TEST(Pfield, RoundTripAndLightsJson) {
  TempDir tmp;
  std::vector<SphereLight> lights = {{{-60, 40, 350}, 30, 500}, {{80, -50, 500}, 30, 800}};
  auto manifest = testing::write_analytic_capture(tmp.path(), grid(4, 200), 96, 48, scene(lights));
  Capture cap = load_capture(manifest);
  auto b = build_direct(cap, quiet());
  ASSERT_EQ(b.direct.clusters().size(), 2u);
  fs::path out = tmp / "f.pfield";
  write_pfield(out, cap, b, 1.0);
  PfieldReader rd(out);
  PfieldMeta meta = read_pfield_meta(rd);
  EXPECT_EQ(meta.probes, cap.probes.size());
  EXPECT_DOUBLE_EQ(meta.threshold, b.split.threshold);
  DirectLight d = read_pfield_direct(rd, cap.probes.size());
  ASSERT_EQ(d.clusters().size(), b.direct.clusters().size());
  Rng rng(1, 1);
  for (int i = 0; i < 2000; ++i) {
    const Vec2 ux = uniform2(rng);
    Vec3 x(-150 + 300 * ux.x, -150 + 300 * ux.y, 0);
    const auto& L = lights[i % 2];
    const Vec2 uw = uniform2(rng);
    Vec3 w = normalize(L.c + Vec3(uw.x - 0.5, uw.y - 0.5, 0) * L.r - x);
    Rgb a = b.direct.Li(x, w), c = d.Li(x, w);
    EXPECT_NEAR(a.g, c.g, 2e-3 * std::max(1.0f, a.g));
  }
  // The field opens from the file alone (nonuniform by default, baselines through the manifest).
  auto of = open_field(out, {});
  EXPECT_EQ(of.field->name(), "nonuniform");
  EXPECT_EQ(open_field(out, {"uniform", ""}).field->name(), "uniform");
  // CLI: build and lights --json with exactly the documented keys.
  auto r = testing::run_cli({"build", manifest.string(), "-o", (tmp / "c.pfield").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::run_cli({"lights", (tmp / "c.pfield").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["units"], "mm");
  ASSERT_EQ(j["lights"].size(), 2u);
  for (const auto& l : j["lights"]) {
    // Compact lights: no "normal" (only extended emitters have a fitted one).
    EXPECT_EQ(l.size(), 7u);
    for (const char* k : {"position", "plane", "extent", "hull_area", "power", "rays", "points"})
      EXPECT_TRUE(l.contains(k)) << k;
    EXPECT_EQ(l["plane"], "parallel");
    EXPECT_GE(l["extent"].size(), 3u);
  }
  EXPECT_GE(luminance(Rgb(j["lights"][0]["power"][0], j["lights"][0]["power"][1], j["lights"][0]["power"][2])),
            luminance(Rgb(j["lights"][1]["power"][0], j["lights"][1]["power"][1], j["lights"][1]["power"][2])));
  // The capture moved: a clear error for the baselines and for the field.
  fs::rename(tmp / "probes", tmp / "moved");
  r = testing::run_cli({"probe", (tmp / "c.pfield").string(), "--at", "0,0,0", "-o", (tmp / "x.exr").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(tmp / "x.exr"));
}

TEST(Pfield, CorruptOrTruncatedFilesAreClearErrors) {
  TempDir tmp;
  auto cap = analytic(grid(3, 200), 96, 48, scene({{{0, 0, 400}, 40, 500}}));
  auto b = build_direct(cap, quiet());
  fs::path good = tmp / "g.pfield";
  write_pfield(good, cap, b, 1.0);
  std::ifstream f(good, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto write = [&](const std::vector<char>& v) {
    fs::path p = tmp / "bad.pfield";
    std::ofstream(p, std::ios::binary).write(v.data(), static_cast<std::streamsize>(v.size()));
    return p;
  };
  for (size_t n : {size_t(0), size_t(3), size_t(10), size_t(24), bytes.size() / 2, bytes.size() - 1}) {
    auto v = bytes;
    v.resize(n);
    EXPECT_THROW(PfieldReader{write(v)}, Error) << "truncated to " << n;
  }
  for (size_t k = 0; k < bytes.size(); k += 37) {
    auto v = bytes;
    v[k] ^= 0x5a;
    EXPECT_THROW(
        {
          PfieldReader rd(write(v));
          read_pfield_direct(rd, 0);
          read_pfield_meta(rd);
        },
        Error)
        << "byte " << k;
  }
  // Valid container, bogus counts inside the chunk (the checksum is right): still a clear error.
  PfieldWriter w;
  ByteWriter dw;
  for (int i = 0; i < 12; ++i) dw.f64(i == 3 || i == 6 ? 1.0 : 0.0);
  dw.u64(1ull << 60);
  w.add_chunk(fourcc("DIRC"), dw.data());
  w.write(tmp / "counts.pfield");
  PfieldReader rd(tmp / "counts.pfield");
  EXPECT_THROW(read_pfield_direct(rd, 0), Error);
  EXPECT_THROW(read_pfield_meta(rd), Error);  // META missing
  auto r = testing::run_cli({"lights", write(std::vector<char>(bytes.begin(), bytes.begin() + 40)).string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// Near a probe's horizon: a blob with any pixel within ~1.15 degrees of it (w.n < min_cos = 0.02)
// goes back to the indirect part (the virtual planes' slopes diverge there), whole; a light a few
// degrees higher is clustered as usual.
TEST(DirectClusters, NearHorizonBlobsGoBackToIndirect) {
  auto cap = analytic(grid(3, 200), 256, 128, scene({{{1500, 0, 5}, 40, 500}, {{0, 1500, 200}, 40, 500}}));
  auto b = build_direct(cap, quiet());
  ASSERT_EQ(b.direct.clusters().size(), 1u);
  EXPECT_GT(b.direct.clusters()[0].position.y, 1000);  // the higher light
  // Every probe's view of the low light was handed back (one blob per probe).
  EXPECT_EQ(b.dropped_blobs.size(), cap.probes.size());
  ClusterOptions permissive;
  permissive.min_cos = -1;  // the check is what drops them: without it they would be clustered
  DirectBuildOptions o = quiet();
  o.cluster = permissive;
  EXPECT_LT(build_direct(cap, o).dropped_blobs.size(), cap.probes.size());
}

// Lights at one height far apart must not chain. Two lights at z = 700, 500 mm apart; two dark
// strips at z = 350 hide the left light from the left half of the probes and the right light from
// the right half, so each probe sees one light, and the central rays of neighbouring probes across
// the middle (left probe -> right light, right probe -> left light) cross exactly, at z = 117: a
// perfect pairwise link between two different lights, seen by no common probe. The 3-D meeting
// check of merges (clustering.h) is what keeps them apart.
TEST(DirectClusters, LightsAtOneHeightFarApartDoNotChain) {
  const std::vector<SphereLight> lights = {{{-250, 0, 700}, 20, 500}, {{250, 0, 700}, 20, 500}};
  const std::vector<Blocker> strips = {{350, -260, -125, -1000, 1000}, {350, 125, 260, -1000, 1000}};
  auto cap = analytic(grid(4, 150), 256, 128, scene(lights, strips));
  auto b = build_direct(cap, quiet());
  expect_lights(b.direct, {lights[0].c, lights[1].c}, 0.01);
  for (const auto& c : b.direct.clusters()) EXPECT_EQ(c.probes_seeing, 8);
  // Without the check the crossing links chain the two lights (or pair views of different lights).
  DirectBuildOptions o = quiet();
  o.cluster.merge_check = false;
  auto chained = build_direct(cap, o);
  bool apart = chained.direct.clusters().size() == 2;
  for (const auto& c : chained.direct.clusters()) apart &= c.probes_seeing == 8;
  EXPECT_FALSE(apart) << chained.direct.clusters().size() << " clusters";
}

// Two clusters of one emitter merge. A dark strip at z = 250 hides the light from the middle column
// of probes only: its views fall in two groups (x < 0 and x > 0) with no pair of neighbouring probes
// between them, so the links make two clusters of 10 probes; the reassignment joins them.
TEST(DirectClusters, TwoClustersOfOneEmitterMerge) {
  const SphereLight light{{0, 0, 500}, 30, 500};
  auto cap = analytic(grid(5, 200), 256, 128, scene({light}, {{250, -30, 30, -1000, 1000}}));
  auto b = build_direct(cap, quiet());
  expect_lights(b.direct, {light.c}, 0.01);
  EXPECT_EQ(b.direct.clusters()[0].probes_seeing, 20);
  DirectBuildOptions o = quiet();
  o.cluster.merge_check = false;  // no merge check, no reassignment: the links alone
  EXPECT_EQ(build_direct(cap, o).direct.clusters().size(), 2u);
}

// No ghosts, both ways. A glint (a faint spot one probe sees, as off a shiny surface) is explained
// by no cluster: it goes back to the indirect part and the build says how many rays and how much
// power. A real faint light that only three probes see (dark boards at z = 200 hide it from the
// others) is kept and placed.
TEST(DirectClusters, GlintGoesBackFaintLightSeenByFewProbesIsKept) {
  const SphereLight bright{{300, -250, 500}, 30, 500}, faint{{-300, 200, 400}, 10, 20};
  const std::vector<Blocker> boards = {{200, -275, -40, -30, 130}, {200, -175, -40, 130, 230}, {200, -225, -175, 130, 175}};
  const auto pos = grid(5, 200);
  const Vec3 glint_probe = pos[3], glint_dir = normalize(Vec3(-1, -2, 0.8));
  auto base = scene({bright, faint}, boards);
  testing::RadianceFn f = [=](const Vec3& o, const Vec3& d) {
    if (length(o - glint_probe) < 1e-9 && dot(d, glint_dir) > std::cos(2.0 * kPi / 180)) return Rgb(30.0f);
    return base(o, d);
  };
  auto cap = analytic(pos, 256, 128, f);
  auto b = build_direct(cap, quiet());
  expect_lights(b.direct, {bright.c, faint.c}, 0.01);
  const DirectCluster* fc = nullptr;
  for (const auto& c : b.direct.clusters())
    if (length(c.position - faint.c) < 50) fc = &c;
  ASSERT_NE(fc, nullptr);
  EXPECT_EQ(fc->probes_seeing, 3);
  // The glint's blob, and only it, went back: its rays and power are reported.
  ASSERT_EQ(b.dropped_blobs.size(), 1u);
  EXPECT_EQ(b.dropped_blobs[0].first, 3);
  const SphereMap& map = cap.map;
  int64_t glint_pixels = 0;
  double glint_power = 0;
  for (int r = 0; r < map.height(); ++r)
    for (int c = 0; c < map.width(); ++c)
      if (dot(map.pixel_direction(c, r), glint_dir) > std::cos(2.0 * kPi / 180))
        ++glint_pixels, glint_power += 30.0 * map.pixel_solid_angle(c, r);
  EXPECT_EQ(b.dropped_rays, glint_pixels);
  EXPECT_NEAR(luminance(b.dropped_power), glint_power, 1e-3 * glint_power);
  EXPECT_NEAR(dropped_share(b), glint_power / luminance(b.direct_power), 1e-9);
}

// Version 1 files (planes parallel to the capture plane, no frames, no required_chunks) still load.
TEST(Pfield, Version1FilesStillLoad) {
  TempDir tmp;
  auto cap = analytic(grid(3, 200), 96, 48, scene({{{0, 0, 400}, 40, 500}}));
  auto b = build_direct(cap, quiet());
  fs::path v2 = tmp / "v2.pfield", v1 = tmp / "v1.pfield";
  write_pfield(v2, cap, b, 1.0);
  PfieldReader rd2(v2);
  auto meta = nlohmann::json::parse(std::string(rd2.chunk(fourcc("META")).begin(), rd2.chunk(fourcc("META")).end()));
  meta.erase("required_chunks");
  std::string text = meta.dump();
  PfieldWriter w;
  w.set_version(1);
  w.add_chunk(fourcc("META"), std::vector<uint8_t>(text.begin(), text.end()));
  ByteWriter dw;
  b.direct.serialize(dw, 1);
  w.add_chunk(fourcc("DIRC"), dw.data());
  w.write(v1);
  PfieldReader rd(v1);
  EXPECT_EQ(rd.version(), 1u);
  read_pfield_meta(rd);
  DirectLight d = read_pfield_direct(rd, cap.probes.size());
  ASSERT_EQ(d.clusters().size(), b.direct.clusters().size());
  for (size_t c = 0; c < d.clusters().size(); ++c) {
    EXPECT_FALSE(d.clusters()[c].oriented);
    EXPECT_NEAR(length(d.clusters()[c].position - b.direct.clusters()[c].position), 0, 1e-9);
    EXPECT_GE(d.clusters()[c].extent.size(), 3u);
  }
  for (double x : {-100.0, 0.0, 80.0}) {
    Vec3 p(x, 20, 0), wv = normalize(Vec3(0, 0, 400) - p);
    EXPECT_NEAR(d.Li(p, wv).g, b.direct.Li(p, wv).g, 2e-3 * std::max(1.0f, b.direct.Li(p, wv).g));
  }
}

// A file whose META names a chunk this build does not know is refused, with the chunk named.
TEST(Pfield, UnknownRequiredChunkIsRefused) {
  TempDir tmp;
  auto cap = analytic(grid(3, 200), 96, 48, scene({{{0, 0, 400}, 40, 500}}));
  auto b = build_direct(cap, quiet());
  PfieldWriter extra;
  extra.add_chunk(fourcc("ZZRS"), {1, 2, 3});
  fs::path f = tmp / "new.pfield";
  write_pfield(f, cap, b, 1.0, extra);
  try {
    PfieldReader rd(f);
    read_pfield_meta(rd);
    FAIL() << "a file requiring an unknown chunk was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'ZZRS'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not know"), std::string::npos) << e.what();
  }
  auto r = testing::run_cli({"lights", f.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // The same file without the chunk loads, and lists META and DIRC as required.
  fs::path g = tmp / "plain.pfield";
  write_pfield(g, cap, b, 1.0);
  PfieldReader rd(g);
  EXPECT_EQ(rd.version(), 2u);
  EXPECT_NO_THROW(read_pfield_meta(rd));
  auto meta = nlohmann::json::parse(std::string(rd.chunk(fourcc("META")).begin(), rd.chunk(fourcc("META")).end()));
  EXPECT_EQ(meta["required_chunks"], nlohmann::json::array({"META", "DIRC"}));
}

TEST(DirectTwoLights, ThreeLightsPlacedAndHeldOutDirectErrorBelowUniform) {
  PF_REQUIRE_DATA(dir, "two_lights");
  auto cap = std::make_shared<Capture>(load_capture(dir / "manifest.json"));
  auto b = build_direct(*cap, quiet());
  auto truth = nlohmann::json::parse(std::ifstream(dir / "truth.json"));
  std::vector<Vec3> centres;
  for (const auto& l : truth["lights"]) centres.push_back({l["center"][0], l["center"][1], l["center"][2]});
  expect_lights(b.direct, centres, 0.01);
  auto icap = std::make_shared<Capture>(indirect_capture(*cap, b.used_masks));
  NonUniformField nu(std::make_shared<DirectLight>(b.direct), std::make_shared<UniformLightField>(icap), 0.5);
  UniformLightField uni(cap);
  Manifest held = load_manifest(dir / "heldout.json", ManifestKind::Capture);
  auto e_nu = evaluate_field(nu, held);
  auto e_uni = evaluate_field(uni, held);
  ASSERT_TRUE(e_nu.direct && e_uni.direct);
  EXPECT_LT(*e_nu.direct, *e_uni.direct);
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {

// The Akl-Toussaint pre-filter keeps every hull vertex: the filtered hull has the same vertices
// (coordinates, in order) as the full CGAL hull, with duplicates and collinear boundary points.
TEST(DirectHull, FilteredHullEqualsFullHull) {
  Rng rng(3, 4);
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<Vec2> p;
    for (int i = 0; i < 3000; ++i) {
      double a = 2 * kPi * rng.uniform(), r = std::sqrt(rng.uniform()) * (1 + trial);
      p.push_back(Vec2(r * std::cos(a), 0.5 * r * std::sin(a)));
    }
    for (int i = 0; i < 40; ++i) p.push_back(Vec2(-2 + 0.1 * i, -3.0));  // a collinear bottom edge
    for (int i = 0; i < 50; ++i) p.push_back(p[static_cast<size_t>(rng.uniform() * 3000)]);  // duplicates
    auto full = convex_hull_2d(p), filtered = convex_hull_filtered(p);
    EXPECT_LT(hull_candidates(p).size(), p.size() / 4);
    ASSERT_EQ(full.size(), filtered.size());
    for (size_t k = 0; k < full.size(); ++k) {
      EXPECT_EQ(p[full[k]].x, p[filtered[k]].x);
      EXPECT_EQ(p[full[k]].y, p[filtered[k]].y);
    }
  }
}

// The grid version of the greedy representative points equals a direct transcription of the
// paper's three steps (brightest first, ties by index; nearest unassigned within the radius, ties
// by index; the point moves to the mean).
TEST(DirectPoints, GreedyMatchesBruteForce) {
  Rng rng(8, 1);
  std::vector<Vec2> q;
  std::vector<double> bright;
  for (int i = 0; i < 1500; ++i) {
    const Vec2 u = uniform2(rng);
    q.push_back(Vec2(10 * u.x, 6 * u.y));
    bright.push_back(std::floor(4 * rng.uniform()));  // many ties
  }
  for (int i = 0; i < 30; ++i) q.push_back(q[i * 7]), bright.push_back(bright[i * 7]);  // duplicates
  const double radius = 0.35;
  std::vector<int> order(q.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return bright[a] > bright[b]; });
  std::vector<char> used(q.size(), 0);
  std::vector<Vec2> ref;
  for (int seed : order) {
    if (used[seed]) continue;
    used[seed] = 1;
    Vec2 sum = q[seed], p = q[seed];
    double cnt = 1;
    while (true) {
      int best = -1;
      double bd = 0;
      for (int i = 0; i < static_cast<int>(q.size()); ++i) {
        if (used[i]) continue;
        Vec2 d = q[i] - p;
        double d2 = dot(d, d);
        if (d2 <= radius * radius && (best < 0 || d2 < bd)) bd = d2, best = i;
      }
      if (best < 0) break;
      used[best] = 1;
      sum = sum + q[best];
      cnt += 1;
      p = sum * (1.0 / cnt);
    }
    ref.push_back(p);
  }
  auto got = representative_points(q, bright, radius);
  ASSERT_EQ(got.size(), ref.size());
  for (size_t k = 0; k < ref.size(); ++k) {
    EXPECT_EQ(got[k].x, ref[k].x);
    EXPECT_EQ(got[k].y, ref[k].y);
  }
}

}  // namespace
}  // namespace pf
