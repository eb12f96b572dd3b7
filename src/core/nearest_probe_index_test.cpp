#include "core/nearest_probe_index.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/rng.h"

namespace pf {
namespace {

// What the index must reproduce: every active point sorted by (squared distance, index).
std::vector<std::pair<double, size_t>> brute_force(const std::vector<Vec2>& xy, Vec2 s, size_t k,
                                                   const std::vector<char>& active) {
  std::vector<std::pair<double, size_t>> all;
  for (size_t p = 0; p < xy.size(); ++p)
    if (active.empty() || active[p]) all.emplace_back(dot(xy[p] - s, xy[p] - s), p);
  const size_t m = std::min(k, all.size());
  std::partial_sort(all.begin(), all.begin() + static_cast<long>(m), all.end());
  all.resize(m);
  return all;
}

// Layouts: a regular grid (exact ties at cell centres and on the grid lines), a jittered one with a
// hole, and a sparse random scatter. Queries inside, just outside (where a ring's corner cells are
// nearer than its side: the bound of the single-nearest search before 2026-12-21 skipped them) and
// far outside; with and without a checkerboard of active points.
TEST(NearestProbeIndex, SameProbesInTheSameOrderAsAFullSort) {
  Rng rng(3, 7);
  std::vector<std::vector<Vec2>> layouts(3);
  for (int j = 0; j < 13; ++j)
    for (int i = 0; i < 13; ++i) {
      layouts[0].push_back(Vec2(-250 + i * 500.0 / 12, -250 + j * 500.0 / 12));
      if (std::abs(i - 6) > 1 || std::abs(j - 6) > 1)
        layouts[1].push_back(Vec2(-250 + i * 40.0 + 9 * rng.uniform(), -250 + j * 40.0 + 9 * rng.uniform()));
    }
  for (int p = 0; p < 40; ++p) layouts[2].push_back(Vec2(-250 + 500 * rng.uniform(), -250 + 500 * rng.uniform()));
  int checked = 0;
  std::vector<std::pair<double, size_t>> got;
  for (const auto& xy : layouts) {
    const NearestProbeIndex idx(xy);
    std::vector<char> fold(xy.size());
    for (size_t p = 0; p < xy.size(); ++p) fold[p] = static_cast<char>(p % 2);
    std::vector<Vec2> queries = {Vec2(0, 0), Vec2(500.0 / 24, 500.0 / 24), Vec2(-250, -250), Vec2(900, -40),
                                 Vec2(-1200, 1300)};
    for (int q = 0; q < 300; ++q) queries.push_back(Vec2(-600 + 1200 * rng.uniform(), -600 + 1200 * rng.uniform()));
    const std::vector<std::vector<char>> actives = {{}, fold};
    for (const Vec2 s : queries) {
      ASSERT_EQ(static_cast<size_t>(idx.nearest(s)), brute_force(xy, s, 1, {})[0].second) << s.x << "," << s.y;
      for (size_t k : {size_t(1), size_t(4), size_t(9), size_t(200)})
        for (const auto& a : actives) {
          idx.nearest(s, k, a, &got);
          ASSERT_EQ(got, brute_force(xy, s, k, a)) << s.x << "," << s.y << " k " << k;
          ++checked;
        }
    }
  }
  EXPECT_EQ(checked, 3 * 305 * 4 * 2);
  // Rasters: queries over and beyond the raster's rectangle, cells from a fraction of the spacing
  // to several, against the index (itself checked against the full sort above).
  int from_raster = 0;
  for (const auto& xy : layouts) {
    const NearestProbeIndex idx(xy);
    std::vector<char> fold(xy.size());
    for (size_t p = 0; p < xy.size(); ++p) fold[p] = static_cast<char>(p % 2);
    for (size_t k : {size_t(1), size_t(9), size_t(200)})
      for (const auto& a : {std::vector<char>{}, fold})
        for (double cell : {7.1, 41.0, 130.0}) {
          const NearestProbeRaster raster(idx, k, a, Vec2(-400, -300), Vec2(350, 420), cell);
          std::vector<std::pair<double, size_t>> want;
          for (int q = 0; q < 400; ++q) {
            // The first few on the regular layout's ties (cell centres, grid lines).
            const Vec2 s = q < 3 ? std::vector<Vec2>{Vec2(500.0 / 24, 500.0 / 24), Vec2(0, 500.0 / 24), Vec2(-250, 0)}[q]
                                 : Vec2(-500 + 1000 * rng.uniform(), -500 + 1000 * rng.uniform());
            raster.nearest(s, &got);
            idx.nearest(s, k, a, &want);
            ASSERT_EQ(got, want) << s.x << "," << s.y << " k " << k << " cell " << cell;
            from_raster += s.x >= -400 && s.x < 350 && s.y >= -300 && s.y < 420;
          }
        }
  }
  EXPECT_GT(from_raster, 3 * 3 * 2 * 3 * 400 / 2);
  // No points: nothing.
  got = {{1, 1}};
  NearestProbeIndex().nearest(Vec2(0, 0), 3, {}, &got);
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(NearestProbeIndex().nearest(Vec2(0, 0)), -1);
}

}  // namespace
}  // namespace pf
