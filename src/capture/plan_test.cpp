// Adaptive capture planning from a white-board image.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "capture/plan.h"
#include "core/error.h"
#include "io/image_io.h"
#include "io/manifest.h"
#include "testing/testing.h"

namespace pf {
namespace {
namespace fs = std::filesystem;

// A board with one sharp shadow edge along the line x = 0.3 + 0.2 y (stage [0,1]^2): lit at E = 1
// left of it, shadowed at 0.2 right of it, a mild gradient on top, plus a little pixel noise.
Board edge_board(int size = 128) {
  Board b;
  b.width = b.height = size;
  b.stage = {0, 1, 0, 1};
  b.E.resize(size * size);
  uint32_t h = 12345;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      Vec2 p = b.to_stage(c + 0.5, r + 0.5);
      double e = (p.x < 0.3 + 0.2 * p.y ? 1.0 : 0.2) * (1 + 0.1 * p.y);
      h = h * 1664525u + 1013904223u;
      e *= 1 + 0.02 * ((h >> 8) * 0x1p-24 - 0.5);
      b.E[r * size + c] = e;
    }
  return b;
}

double edge_distance(const Vec2& p) {  // distance to the line x - 0.2 y - 0.3 = 0
  return std::abs(p.x - 0.2 * p.y - 0.3) / std::sqrt(1 + 0.04);
}

int near_edge(const std::vector<Vec2>& pts, double d) {
  int n = 0;
  for (const auto& p : pts) n += edge_distance(p) < d;
  return n;
}

TEST(Plan, SharpShadowEdgeGetsMorePositions) {
  Board b = edge_board();
  PlanOptions o;
  o.count = 49;
  PlanResult plan = plan_positions(b, o);
  ASSERT_EQ(plan.positions.size(), 49u);
  // No two positions coincide (a duplicate is invisible to the triangulation, not to a rig).
  double dmin = 1e9;
  for (size_t i = 0; i < plan.positions.size(); ++i)
    for (size_t j = i + 1; j < plan.positions.size(); ++j) dmin = std::min(dmin, length(plan.positions[i] - plan.positions[j]));
  EXPECT_GT(dmin, 0.5 / 128);
  auto grid = grid_plan(b.stage, 49);
  const double band = 0.05;  // a band of 10% of the stage width around the edge
  int plan_near = near_edge(plan.positions, band), grid_near = near_edge(grid, band);
  std::printf("positions within %.2f of the edge: plan %d, grid %d (of 49)\n", band, plan_near, grid_near);
  EXPECT_GE(plan_near, 2 * grid_near);
  EXPECT_GE(plan_near, 12);
  // And it interpolates the board better than the grid.
  std::vector<double> gv;
  for (const auto& p : grid) gv.push_back(smooth_board(b, o.smoothing_px).sample(p));
  double grid_err = stage_irradiance_error(smooth_board(b, o.smoothing_px), grid, gv);
  std::printf("board error: plan %.4f, grid %.4f\n", plan.board_error, grid_err);
  EXPECT_LT(plan.board_error, 0.7 * grid_err);
}

// (No determinism claim here: the planner has no random numbers and no threads, so two runs in one
// process could not differ; plan.h states it is deterministic by construction.)
TEST(Plan, CornersFirstAndInsideTheStage) {
  Board b = edge_board(64);
  b.stage = {-250, 250, -100, 300};
  PlanOptions o;
  o.count = 20;
  PlanResult a = plan_positions(b, o);
  ASSERT_EQ(a.positions.size(), 20u);
  for (size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_GE(a.positions[i].x, -250);
    EXPECT_LE(a.positions[i].x, 250);
    EXPECT_GE(a.positions[i].y, -100);
    EXPECT_LE(a.positions[i].y, 300);
  }
  int corners = 0;
  for (const auto& p : a.positions) corners += (p.x == -250 || p.x == 250) && (p.y == -100 || p.y == 300);
  EXPECT_EQ(corners, 4);
  // Corners come first.
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE((a.positions[i].x == -250 || a.positions[i].x == 250) &&
                (a.positions[i].y == -100 || a.positions[i].y == 300));
}

TEST(Plan, InterpolationErrorIsExactForLinearIrradiance) {
  Board b;
  b.width = 40, b.height = 30;
  b.stage = {0, 4, 0, 3};
  for (int r = 0; r < b.height; ++r)
    for (int c = 0; c < b.width; ++c) {
      Vec2 p = b.to_stage(c + 0.5, r + 0.5);
      b.E.push_back(1 + 0.5 * p.x - 0.2 * p.y);
    }
  std::vector<Vec2> pts = {{0, 0}, {4, 0}, {0, 3}, {4, 3}, {1.3, 2.1}, {2.9, 0.7}};
  std::vector<double> v;
  for (const auto& p : pts) v.push_back(1 + 0.5 * p.x - 0.2 * p.y);
  EXPECT_LT(stage_irradiance_error(b, pts, v), 1e-12);
  // A wrong value (+1) at one vertex costs exactly its hat function summed over the pixel centres,
  // over the board's sum. The hat comes from a brute-force Delaunay (empty circumcircles) here.
  const size_t k = 4;
  v[k] += 1.0;
  std::vector<std::array<size_t, 3>> star;
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j)
      for (size_t l = j + 1; l < pts.size(); ++l) {
        if (i != k && j != k && l != k) continue;
        const Vec2 a = pts[i], p = pts[j], q = pts[l];
        const double d = 2 * (a.x * (p.y - q.y) + p.x * (q.y - a.y) + q.x * (a.y - p.y));
        if (std::abs(d) < 1e-12) continue;
        const double a2 = a.x * a.x + a.y * a.y, p2 = p.x * p.x + p.y * p.y, q2 = q.x * q.x + q.y * q.y;
        const Vec2 o((a2 * (p.y - q.y) + p2 * (q.y - a.y) + q2 * (a.y - p.y)) / d,
                     (a2 * (q.x - p.x) + p2 * (a.x - q.x) + q2 * (p.x - a.x)) / d);
        bool empty = true;
        for (size_t m = 0; m < pts.size(); ++m)
          if (m != i && m != j && m != l) empty &= length(pts[m] - o) > length(a - o) + 1e-9;
        if (empty) star.push_back({i, j, l});
      }
  double hat_sum = 0, board_sum = 0, star_area = 0;
  auto cross2 = [](Vec2 u, Vec2 w) { return u.x * w.y - u.y * w.x; };
  for (const auto& t : star) star_area += std::abs(cross2(pts[t[1]] - pts[t[0]], pts[t[2]] - pts[t[0]])) / 2;
  for (int r = 0; r < b.height; ++r)
    for (int c = 0; c < b.width; ++c) {
      const Vec2 x = b.to_stage(c + 0.5, r + 0.5);
      board_sum += b.at(c, r);
      for (const auto& t : star) {  // the barycentric weight of vertex k in the triangle holding x
        const Vec2 a = pts[t[0]], p = pts[t[1]], q = pts[t[2]];
        const double area = cross2(p - a, q - a);
        const double l[3] = {cross2(p - x, q - x) / area, cross2(q - x, a - x) / area, cross2(a - x, p - x) / area};
        if (std::min({l[0], l[1], l[2]}) < -1e-12) continue;
        hat_sum += l[t[0] == k ? 0 : t[1] == k ? 1 : 2];
        break;
      }
    }
  EXPECT_NEAR(stage_irradiance_error(b, pts, v), hat_sum / board_sum, 1e-12);
  // And that pixel sum is the hat's integral (star area / 3) over the board's (12 x 1.7), to the grid.
  EXPECT_NEAR(hat_sum / board_sum, star_area / 3 / 20.4, 0.01 * star_area / 3 / 20.4);
}

TEST(Plan, CommandWritesPositionsAndPreview) {
  testing::TempDir dir;
  Board b = edge_board(64);
  Image img(b.width, b.height);
  for (size_t i = 0; i < img.size(); ++i) img.pixels[i] = Rgb(static_cast<float>(b.E[i] * 0.8 / M_PI));
  write_exr(dir / "board.exr", img);
  auto r = testing::run_cli({"plan", (dir / "board.exr").string(), "--count", "25", "--stage", "-250,250,-250,250",
                             "-o", (dir / "pos.json").string(), "--png", (dir / "plan.png").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Manifest m = load_manifest(dir / "pos.json", ManifestKind::Positions);
  ASSERT_EQ(m.probes.size(), 25u);
  EXPECT_EQ(m.probes[0].id, "p000");
  EXPECT_EQ(m.units, "mm");
  ImageInfo info = read_image_info(dir / "plan.png");
  EXPECT_GE(info.width, 512);
  auto bad = testing::run_cli({"plan", (dir / "board.exr").string(), "--count", "25", "--stage", "1,0,0,1", "-o",
                               (dir / "bad.json").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--stage"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "bad.json"));
}

TEST(Plan, TwoLightsBoardPlanBeatsGridOnTheBoard) {
  PF_REQUIRE_DATA(data, "two_lights");
  Board b = board_from_image(read_image(data / "whiteboard.exr"), {-250, 250, -250, 250});
  PlanOptions o;
  o.count = 49;
  PlanResult plan = plan_positions(b, o);
  Board sm = smooth_board(b, o.smoothing_px);
  auto grid = grid_plan(b.stage, 49);
  std::vector<double> gv;
  for (const auto& p : grid) gv.push_back(sm.sample(p));
  const double grid_err = stage_irradiance_error(sm, grid, gv);
  std::printf("two_lights board error: plan %.5f, grid %.5f (%s)\n", plan.board_error, grid_err, plan.method.c_str());
  // The planner starts from this grid and keeps only improvements, so "no worse" cannot fail: it must
  // find a clear one (the board is smooth, no occluders: less room than SharpShadowEdge's 0.7).
  EXPECT_LT(plan.board_error, 0.8 * grid_err);
}

}  // namespace
}  // namespace pf
