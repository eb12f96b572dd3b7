// The consensus extent (direct/consensus_extent.h): the region most footprints agree on.
#include <gtest/gtest.h>

#include "direct/consensus_extent.h"

namespace pf {
namespace {

Footprint square(Vec2 c, double half) {
  return Footprint{{c + Vec2(-half, -half), c + Vec2(half, -half), c + Vec2(half, half), c + Vec2(-half, half)}};
}

TEST(DirectExtent, OneOutlierFootprintDoesNotMoveTheCentroid) {
  // Seven views agree on a 60 mm square at (100, 50); one view's blob also holds a second light
  // 300 mm away (its hull spans both). The hull of everything would move ~40 mm toward it.
  std::vector<Footprint> f;
  for (int k = 0; k < 7; ++k) f.push_back(square({100, 50}, 30));
  f.push_back(Footprint{{{70, 20}, {430, 20}, {430, 80}, {70, 80}}});
  auto e = consensus_extent(f);
  EXPECT_EQ(e.need, 4);
  EXPECT_NEAR(e.centroid.x, 100, 1.0);
  EXPECT_NEAR(e.centroid.y, 50, 1.0);
  EXPECT_NEAR(e.area, 3600, 0.03 * 3600);
}

TEST(DirectExtent, ShiftedFootprintsGiveTheMedianRegion) {
  // Footprints shifted by noise: the region half of them cover, centred on the median shift.
  std::vector<Footprint> f;
  for (double dx : {-4.0, -1.0, 0.0, 1.0, 9.0}) f.push_back(square({dx, 0}, 20));
  auto e = consensus_extent(f);
  EXPECT_EQ(e.need, 3);
  // Covered by >= 3 of 5: x from the 3rd smallest left edge (-20) to the 3rd largest right edge
  // (20); the hull of all of them would span [-24, 29] (centroid 2.5).
  EXPECT_NEAR(e.centroid.x, 0.0, 0.5);
  EXPECT_NEAR(e.area, 40 * 40, 0.03 * 40 * 40);
}

TEST(DirectExtent, TwoViewsGiveTheirUnionAndDisjointViewsFallBack) {
  auto e = consensus_extent({square({0, 0}, 10), square({10, 0}, 10)});
  EXPECT_EQ(e.need, 1);
  EXPECT_NEAR(e.area, 30 * 20, 0.05 * 600);
  // Three views that never overlap pairwise: need falls back to 1 (the hull of all of them).
  e = consensus_extent({square({0, 0}, 5), square({100, 0}, 5), square({50, 100}, 5)});
  EXPECT_EQ(e.need, 1);
  EXPECT_GT(e.area, 4000);
}

TEST(DirectExtent, GrownFootprintOfOnePixel) {
  // A light one pixel wide: one intersection grows to an octagon of the pixel's half footprint.
  auto f = grown_footprint({{5, 5}}, 2.0);
  ASSERT_EQ(f.polygon.size(), 8u);
  double a;
  Vec2 c = polygon_centroid(f.polygon, &a);
  EXPECT_NEAR(c.x, 5, 1e-9);
  EXPECT_NEAR(c.y, 5, 1e-9);
  EXPECT_NEAR(a, 2 * std::sqrt(2.0) * 4, 1e-6);  // regular octagon of circumradius 2
}

}  // namespace
}  // namespace pf
