#include "eval/stage_irradiance.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sampling.h"

namespace pf {
namespace {

// Radiance 1 from every direction, 2 where the point's y > 0: E = pi or 2 pi about +Z.
class HalfBrightField : public IlluminationField {
 public:
  Rgb Li(const Vec3& x, const Vec3&) const override { return Rgb(x.y > 0 ? 2.0f : 1.0f); }
  std::optional<LightSample> Sample(const Vec3& x, const Vec3&, Vec2 u) const override {
    Vec3 w = sample_uniform_sphere(u);
    return LightSample{w, Li(x, w), kUniformSpherePdf};
  }
  double Pdf(const Vec3&, const Vec3&, const Vec3&) const override { return kUniformSpherePdf; }
  std::string name() const override { return "half-bright"; }
};

// The board photo of that light on a plane of albedo 0.8 (value = albedo / pi x E), row 0 at y1.
Image board_photo(int n, bool flipped) {
  Image img(n, n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const bool top = (r < n / 2) != flipped;  // row 0 looks at y = y1 > 0
      img.at(c, r) = Rgb(static_cast<float>(0.8 / kPi * (top ? 2 * kPi : kPi)));
    }
  return img;
}

TEST(StageIrradiance, MatchesTheBoardWhereTheFieldIsTheBoardsLight) {
  HalfBrightField f;
  CapturePlane plane;
  const Stage stage{-100, 100, -100, 100};
  StageIrradianceOptions o;
  o.progress = false;
  const StageIrradiance right = stage_irradiance(f, plane, board_from_image(board_photo(32, false), stage), o);
  EXPECT_LT(right.error, 0.02);
  EXPECT_LT(right.noise, 0.02);
  EXPECT_LT(right.error, 1.5 * right.noise + 0.002);  // what remains is the estimate's own noise
  EXPECT_NEAR(right.mean_field, 1.5 * kPi, 0.01 * 1.5 * kPi);
  // The board upside down: half its pixels off by a factor of two.
  const StageIrradiance wrong = stage_irradiance(f, plane, board_from_image(board_photo(32, true), stage), o);
  EXPECT_GT(wrong.error, 0.3);
  // The same seed, the same numbers.
  EXPECT_EQ(stage_irradiance(f, plane, board_from_image(board_photo(32, false), stage), o).field, right.field);
}

TEST(StageIrradiance, BoardIsDownsampledToTheWorkingSize) {
  HalfBrightField f;
  StageIrradianceOptions o;
  o.spp = 4;
  o.max_size = 16;
  o.progress = false;
  const StageIrradiance s = stage_irradiance(f, CapturePlane{}, board_from_image(board_photo(64, false), {0, 1, 0, 1}), o);
  EXPECT_EQ(s.width, 16);
  EXPECT_EQ(s.height, 16);
  EXPECT_EQ(s.field.size(), 256u);
}

}  // namespace
}  // namespace pf
