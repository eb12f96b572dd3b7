#include "eval/metrics.h"

#include <gtest/gtest.h>

namespace pf {
namespace {

Image constant(int w, int h, float v) {
  Image img(w, h);
  for (auto& p : img.pixels) p = Rgb(v);
  return img;
}

TEST(Metrics, IdenticalImagesScoreZero) {
  SphereMap map(Projection::Equirect, 64, 32);
  Image t = constant(64, 32, 1.0f);
  t.at(10, 5) = Rgb(1000.0f);
  ProbeErrors e = probe_errors(t, t, map);
  EXPECT_EQ(e.total, 0);
  ASSERT_TRUE(e.direct.has_value());
  EXPECT_EQ(*e.direct, 0);
  EXPECT_EQ(e.indirect, 0);
}

TEST(Metrics, ScaledPredictionAndGhostLight) {
  SphereMap map(Projection::Equirect, 64, 32);
  Image t = constant(64, 32, 1.0f);
  Image p = constant(64, 32, 1.2f);
  ProbeErrors e = probe_errors(p, t, map);
  EXPECT_NEAR(e.total, 0.2, 1e-5);
  EXPECT_NEAR(e.indirect, 0.2, 1e-5);
  EXPECT_FALSE(e.direct.has_value());  // truth has no light
  // A light the truth has but the prediction misses costs its whole energy in `direct`.
  t.at(40, 10) = Rgb(500.0f);
  p = constant(64, 32, 1.0f);
  e = probe_errors(p, t, map);
  ASSERT_TRUE(e.direct.has_value());
  EXPECT_NEAR(*e.direct, (500.0 - 1.0) / 500.0, 1e-4);
  EXPECT_NEAR(e.indirect, 0, 1e-6);  // the light's block is excluded
}

TEST(Metrics, IrradianceOfConstantSkyIsPi) {
  SphereMap map(Projection::Equirect, 256, 128);
  auto e = probe_irradiance(constant(256, 128, 1.0f), map);
  for (double v : e) EXPECT_NEAR(v, kPi, 1e-3);
}

TEST(Metrics, SummaryPoolsIrradiance) {
  ProbeErrors a, b;
  a.irradiance_pred.fill(2), a.irradiance_true.fill(1);
  b.irradiance_pred.fill(3), b.irradiance_true.fill(3);
  a.total = 0.1, b.total = 0.3;
  EvalSummary s = summarise({a, b});
  EXPECT_NEAR(s.total, 0.2, 1e-12);
  EXPECT_NEAR(s.irradiance_mean, 1.0 / 4.0, 1e-12);
}

}  // namespace
}  // namespace pf
