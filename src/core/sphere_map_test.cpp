#include "core/sphere_map.h"

#include <gtest/gtest.h>

#include "core/rng.h"
#include "core/sampling.h"

namespace pf {
namespace {

TEST(SphereMap, EquirectConventions) {
  SphereMap m(Projection::Equirect, 256, 128);
  // Centre column looks along +X; row 0 looks up; right of centre turns towards -Y.
  Vec3 centre = *m.direction(128, 64);
  EXPECT_NEAR(centre.x, 1, 1e-12);
  Vec3 up = *m.direction(128, 0);
  EXPECT_NEAR(up.z, 1, 1e-12);
  Vec3 right = *m.direction(192, 64);
  EXPECT_NEAR(right.y, -1, 1e-12);
  // Pixel (c, r): theta = pi (r + 1/2) / H, phi = pi (1 - 2 (c + 1/2) / W).
  Vec3 d = m.pixel_direction(10, 20);
  double theta = kPi * 20.5 / 128, phi = kPi * (1 - 2 * 10.5 / 256);
  EXPECT_NEAR(d.x, std::sin(theta) * std::cos(phi), 1e-12);
  EXPECT_NEAR(d.y, std::sin(theta) * std::sin(phi), 1e-12);
  EXPECT_NEAR(d.z, std::cos(theta), 1e-12);
}

TEST(SphereMap, AngularConventions) {
  SphereMap m(Projection::Angular, 100, 100);
  EXPECT_NEAR(m.direction(50, 50)->x, 1, 1e-12);
  Vec3 up = *m.direction(50, 25);  // halfway to the top rim: 90 degrees from +X, towards +Z
  EXPECT_NEAR(up.z, 1, 1e-12);
  Vec3 right = *m.direction(75, 50);
  EXPECT_NEAR(right.y, -1, 1e-12);
  EXPECT_FALSE(m.direction(1, 1).has_value());  // outside the disc
}

class RoundTrip : public ::testing::TestWithParam<Projection> {};

TEST_P(RoundTrip, DirectionToPixelAndBack) {
  SphereMap m(GetParam(), GetParam() == Projection::Equirect ? 200 : 150, GetParam() == Projection::Equirect ? 100 : 150);
  Rng rng(1, 2);
  for (int i = 0; i < 10000; ++i) {
    Vec3 w = sample_uniform_sphere(uniform2(rng));
    if (GetParam() == Projection::Angular && w.x < -0.999) continue;  // the back pole is a circle
    Vec2 xy = m.coordinates(w);
    auto back = m.direction(xy.x, xy.y);
    ASSERT_TRUE(back.has_value());
    EXPECT_NEAR(length(*back - w), 0, 1e-9) << w.x << " " << w.y << " " << w.z;
  }
}

TEST_P(RoundTrip, SolidAnglesSumToFourPi) {
  SphereMap m(GetParam(), GetParam() == Projection::Equirect ? 256 : 128, 128);
  double sum = 0;
  for (int r = 0; r < m.height(); ++r)
    for (int c = 0; c < m.width(); ++c) sum += m.pixel_solid_angle(c, r);
  EXPECT_NEAR(sum, 4 * kPi, GetParam() == Projection::Equirect ? 1e-9 : 0.02);
}

TEST_P(RoundTrip, JacobianIntegratesToFourPi) {
  SphereMap m(GetParam(), 64, GetParam() == Projection::Equirect ? 32 : 64);
  double sum = 0;
  const int k = 8;
  for (int y = 0; y < m.height() * k; ++y)
    for (int x = 0; x < m.width() * k; ++x) sum += m.jacobian((x + 0.5) / k, (y + 0.5) / k) / (k * k);
  EXPECT_NEAR(sum, 4 * kPi, 0.02);
}

TEST_P(RoundTrip, DirectionJacobianEqualsTheTwoCallsBitForBit) {
  SphereMap m(GetParam(), 64, GetParam() == Projection::Equirect ? 32 : 64);
  for (double y = 0.13; y < m.height(); y += 0.71)
    for (double x = 0.07; x < m.width(); x += 0.53) {
      Vec3 d(9, 9, 9);
      double j = -1;
      bool inside = m.direction_jacobian(x, y, &d, &j);
      auto ref = m.direction(x, y);
      ASSERT_EQ(inside, ref.has_value()) << x << "," << y;
      EXPECT_EQ(j, m.jacobian(x, y)) << x << "," << y;
      if (ref) {
        EXPECT_TRUE(d.x == ref->x && d.y == ref->y && d.z == ref->z) << x << "," << y;
      }
    }
}

INSTANTIATE_TEST_SUITE_P(Projections, RoundTrip, ::testing::Values(Projection::Equirect, Projection::Angular),
                         [](const auto& info) { return std::string(projection_name(info.param)); });

TEST(SphereMap, BilinearWrapsAcrossSeam) {
  SphereMap m(Projection::Equirect, 8, 4);
  Image img(8, 4);
  for (int r = 0; r < 4; ++r) {
    img.at(0, r) = Rgb(1);
    img.at(7, r) = Rgb(3);
  }
  // x = 0 is the seam between column 7 (left neighbour after wrap) and column 0.
  Rgb v = m.lookup_xy(img, 0.0, 2.0);
  EXPECT_NEAR(v.r, 2.0, 1e-6);
  // The pixel centre returns the pixel exactly.
  EXPECT_NEAR(m.lookup_xy(img, 0.5, 2.5).r, 1.0, 1e-6);
}

}  // namespace
}  // namespace pf
