#include "field/probe_fields.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "field/field_factory.h"
#include "testing/testing.h"

namespace pf {
namespace {

// A light field consistent with free space: radiance depends on where the line meets z = 0 and on
// the direction only, linearly in the crossing point. The uniform field must reproduce it exactly.
Rgb linear_field(const Vec3& p, const Vec3& w) {
  double t = -p.z / w.z;
  Vec3 q = p + w * t;
  float base = static_cast<float>(1.0 + 0.5 * (w.x + 1) + 0.25 * (w.z + 1));
  return Rgb(base + static_cast<float>(0.002 * q.x), base + static_cast<float>(0.001 * q.y), base);
}

std::shared_ptr<Capture> grid_capture(int n, double half, int w, int h, const testing::RadianceFn& f) {
  Manifest m;
  std::vector<Image> imgs;
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) {
      Vec3 pos(-half + 2 * half * ix / (n - 1), -half + 2 * half * iy / (n - 1), 0);
      ProbeEntry e;
      e.id = "p" + std::to_string(iy * n + ix);
      e.position = pos;
      m.probes.push_back(e);
      imgs.push_back(testing::analytic_probe(pos, w, h, f));
    }
  return std::make_shared<Capture>(make_capture(m, std::move(imgs)));
}

TEST(UniformLightField, ReproducesProbesAtTheirPositions) {
  auto cap = grid_capture(3, 100, 64, 32, linear_field);
  UniformLightField f(cap);
  const Probe& p = cap->probes[4];
  for (int r = 1; r < 32; r += 5)
    for (int c = 0; c < 64; c += 7) {
      Vec3 w = cap->map.pixel_direction(c, r);
      Rgb a = f.Li(p.position, w), b = p.image.at(c, r);
      EXPECT_NEAR(a.r, b.r, 1e-5);
      EXPECT_NEAR(a.g, b.g, 1e-5);
    }
}

TEST(UniformLightField, InterpolatesLinearlyOffTheGridAndOffThePlane) {
  auto cap = grid_capture(4, 150, 128, 64, linear_field);
  UniformLightField f(cap);
  SphereMap& map = cap->map;
  Rng rng(3, 4);
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    // Pixel-centre directions so the bilinear lookup is exact; points above and below the plane.
    int c = static_cast<int>(rng.uniform() * 128), r = 8 + static_cast<int>(rng.uniform() * 48);
    Vec3 w = map.pixel_direction(c, r);
    const double uz = rng.uniform();  // z, then y and x (core/rng.h: uniform2)
    const Vec2 u = uniform2(rng);
    Vec3 x(-120 + 240 * u.x, -120 + 240 * u.y, -50 + 100 * uz);
    Vec2 q;
    ASSERT_TRUE(cap->plane.intersect_line(x, w, &q));
    if (std::abs(q.x) > 150 || std::abs(q.y) > 150) continue;
    Rgb got = f.Li(x, w), want = linear_field(x, w);
    EXPECT_NEAR(got.r, want.r, 1e-4);
    EXPECT_NEAR(got.g, want.g, 1e-4);
    ++checked;
  }
  EXPECT_GT(checked, 200);
}

TEST(UniformLightField, GridCellsAreSplitOnOneDiagonal) {
  auto cap = grid_capture(4, 150, 16, 8, linear_field);
  UniformLightField f(cap);
  const auto& tris = f.triangulation().triangles();
  ASSERT_EQ(tris.size(), 18u);  // 9 cells, 2 triangles each
  // Every triangle's diagonal edge runs in the same direction.
  const auto& pts = f.triangulation().points();
  int slope_sign = 0;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) {
      Vec2 d = pts[t[(k + 1) % 3]] - pts[t[k]];
      if (std::abs(d.x) > 1 && std::abs(d.y) > 1) {
        int s = (d.x * d.y > 0) ? 1 : -1;
        if (slope_sign == 0) slope_sign = s;
        EXPECT_EQ(s, slope_sign);
      }
    }
}

TEST(NearestProbeField, PicksTheProbeNearestTheCrossing) {
  auto cap = grid_capture(3, 100, 32, 16, linear_field);
  NearestProbeField f(cap);
  // From (90, 90, 50) looking straight down the line meets the plane at (90, 90): probe 8 (100, 100).
  EXPECT_EQ(cap->probes[f.probe_for(Vec3(90, 90, 50), Vec3(0, 0, -1))].id, "p8");
  // The same point, a slanted ray, crosses near (-10, 90): probe 7 (0, 100).
  Vec3 w = normalize(Vec3(1, 0, 0.5));
  EXPECT_EQ(cap->probes[f.probe_for(Vec3(90, 90, 50), w)].id, "p7");
  // Brute force agrees everywhere.
  NearestProbeIndex idx = index_probes(*cap);
  Rng rng(9, 9);
  for (int i = 0; i < 5000; ++i) {
    const Vec2 u = uniform2(rng);
    Vec2 q(-300 + 600 * u.x, -300 + 600 * u.y);
    int best = 0;
    for (size_t k = 1; k < cap->probes.size(); ++k)
      if (length_squared(cap->probes[k].position - Vec3(q.x, q.y, 0)) <
          length_squared(cap->probes[best].position - Vec3(q.x, q.y, 0)))
        best = static_cast<int>(k);
    ASSERT_EQ(idx.nearest(q), best);
  }
  // Far off the grid: the corner probes.
  EXPECT_EQ(cap->probes[idx.nearest(Vec2(1e6, 1e6))].id, "p8");
  EXPECT_EQ(cap->probes[idx.nearest(Vec2(-1e6, -1e6))].id, "p0");
  EXPECT_EQ(cap->probes[idx.nearest(Vec2(-1e6, 1e6))].id, "p6");
  // Farther than the cell's int cast holds (the pfield fuzz target's query: undefined behaviour that
  // UBSan reports): a probe. At 1e30 the probes' coordinates vanish in the distances' rounding, so
  // every probe is equally near and the lowest index wins, as in a full sort.
  EXPECT_EQ(idx.nearest(Vec2(1e30, 1e30)), 0);
  // So far that every squared distance overflows: still a probe (it returned -1 before).
  EXPECT_GE(idx.nearest(Vec2(1e300, 1e300)), 0);
}

TEST(SingleProbeField, DefaultsToTheCentreProbeAndIgnoresPosition) {
  auto cap = grid_capture(3, 100, 32, 16, linear_field);
  SingleProbeField f(cap);
  EXPECT_EQ(f.probe().id, "p4");
  Vec3 w = cap->map.pixel_direction(5, 5);
  Rgb a = f.Li(Vec3(0, 0, 0), w), b = f.Li(Vec3(500, -300, 80), w);
  EXPECT_EQ(a, b);
  EXPECT_THROW(SingleProbeField(cap, "nope"), Error);
}

TEST(CaptureFields, FallBackToNearestWithFewProbes) {
  // One probe: every field is that probe, wherever it is asked and in every direction.
  {
    Manifest m1;
    ProbeEntry e;
    e.id = "only";
    e.position = Vec3(30, -20, 0);
    m1.probes.push_back(e);
    std::vector<Image> img1{testing::analytic_probe(e.position, 16, 8, linear_field)};
    auto one = std::make_shared<Capture>(make_capture(m1, std::move(img1)));
    const Probe& p = one->probes[0];
    for (std::string name : {"single", "nearest", "uniform"}) {
      auto f = make_capture_field(one, FieldRequest{name, ""});
      for (Vec3 x : {Vec3(30, -20, 0), Vec3(-150, 90, 0), Vec3(200, 40, -60), Vec3(-10, -300, 120)})
        for (int r = 0; r < 8; ++r)
          for (int c = 0; c < 16; ++c) {
            Rgb a = f->Li(x, one->map.pixel_direction(c, r)), b = p.image.at(c, r);
            ASSERT_NEAR(a.r, b.r, 1e-5 * b.r) << name << " pixel " << c << "," << r;
            ASSERT_NEAR(a.g, b.g, 1e-5 * b.g) << name << " pixel " << c << "," << r;
            ASSERT_NEAR(a.b, b.b, 1e-5 * b.b) << name << " pixel " << c << "," << r;
          }
    }
  }
  // Collinear probes: no triangulation, nearest.
  Manifest m;
  std::vector<Image> imgs;
  for (int i = 0; i < 3; ++i) {
    ProbeEntry e;
    e.id = "c" + std::to_string(i);
    e.position = Vec3(100.0 * i, 0, 0);
    m.probes.push_back(e);
    imgs.push_back(testing::analytic_probe(e.position, 16, 8, linear_field));
  }
  auto line = std::make_shared<Capture>(make_capture(m, std::move(imgs)));
  EXPECT_TRUE(line->plane.degenerate);
  UniformLightField u(line);
  EXPECT_TRUE(u.triangulation().empty());
  NearestProbeField n(line);
  Vec3 w = line->map.pixel_direction(3, 3);
  EXPECT_EQ(u.Li(Vec3(190, 0, 0), w), n.Li(Vec3(190, 0, 0), w));
}

// Sample's density equals Pdf, and Pdf integrates to one over the sphere.
TEST(CaptureFields, SampleMatchesPdfAndPdfIsNormalised) {
  auto bright = [](const Vec3& p, const Vec3& w) {
    Rgb base = linear_field(p, w) * 0.01f;
    if (dot(w, normalize(Vec3(0.3, 0.2, 1))) > 0.995) base += Rgb(500.0f);
    return base;
  };
  auto cap = grid_capture(3, 100, 64, 32, bright);
  std::vector<std::unique_ptr<CaptureField>> fields;
  fields.push_back(std::make_unique<SingleProbeField>(cap));
  fields.push_back(std::make_unique<NearestProbeField>(cap));
  fields.push_back(std::make_unique<UniformLightField>(cap));
  for (const auto& f : fields) {
    Rng rng(1, 2);
    Vec3 x(10, -20, 5), n(0, 0, 1);
    int toward_light = 0;
    for (int i = 0; i < 2000; ++i) {
      auto s = f->Sample(x, n, uniform2(rng));
      ASSERT_TRUE(s.has_value());
      EXPECT_NEAR(s->pdf, f->Pdf(x, n, s->w), 1e-9 * s->pdf) << f->name();
      if (dot(s->w, normalize(Vec3(0.3, 0.2, 1))) > 0.99) ++toward_light;
    }
    EXPECT_GT(toward_light, 1000) << f->name() << ": importance sampling should favour the light";
    double integral = 0;
    const int N = 200000;
    for (int i = 0; i < N; ++i) {
      Vec3 w = sample_uniform_sphere(uniform2(rng));
      integral += f->Pdf(x, n, w) / kUniformSpherePdf;
    }
    EXPECT_NEAR(integral / N, 1.0, 0.03) << f->name();
  }
}

}  // namespace
}  // namespace pf

namespace pf {
namespace {

Rgb smooth_sky(const Vec3&, const Vec3& w) {
  return Rgb(static_cast<float>(2 + w.x + 0.5 * w.z), static_cast<float>(1.5 + w.y), static_cast<float>(1 + 0.3 * w.z));
}

// Probes stored in another orientation (world_from_camera) or projection give the same field.
TEST(CaptureFields, RotatedAndAngularProbesAgreeWithEquirect) {
  const double c = std::cos(0.7), s = std::sin(0.7);
  Mat3 R{{c, -s, 0, s, c, 0, 0, 0, 1}};
  auto make = [&](Projection proj, const Mat3& rot) {
    Manifest m;
    m.projection = proj;
    std::vector<Image> imgs;
    for (int i = 0; i < 4; ++i) {
      ProbeEntry e;
      e.id = "r" + std::to_string(i);
      e.position = Vec3(100.0 * (i % 2), 100.0 * (i / 2), 0);
      e.world_from_camera = rot;
      m.probes.push_back(e);
      int w = proj == Projection::Equirect ? 256 : 192, h = proj == Projection::Equirect ? 128 : 192;
      SphereMap map(proj, w, h);
      Image img(w, h);
      for (int r = 0; r < h; ++r)
        for (int cc = 0; cc < w; ++cc)
          if (auto d = map.direction(cc + 0.5, r + 0.5)) img.at(cc, r) = smooth_sky(e.position, rot * *d);
      imgs.push_back(std::move(img));
    }
    return std::make_shared<Capture>(make_capture(m, std::move(imgs)));
  };
  UniformLightField plain(make(Projection::Equirect, Mat3::identity()));
  UniformLightField rotated(make(Projection::Equirect, R));
  UniformLightField angular(make(Projection::Angular, Mat3::identity()));
  Rng rng(5, 5);
  for (int i = 0; i < 500; ++i) {
    Vec3 w = sample_uniform_sphere(uniform2(rng));
    if (w.x < -0.95) continue;  // the angular map's back pole is one smeared ring
    const Vec2 ux = uniform2(rng);
    Vec3 x(100 * ux.x, 100 * ux.y, 0);
    Rgb want = smooth_sky(x, w);
    for (const auto* f : {&plain, &rotated, &angular}) {
      Rgb got = f->Li(x, w);
      EXPECT_NEAR(got.r, want.r, 0.03);
      EXPECT_NEAR(got.g, want.g, 0.03);
    }
  }
}

}  // namespace
}  // namespace pf
