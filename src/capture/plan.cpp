#include "capture/plan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/delaunay.h"
#include "core/error.h"

namespace pf {

double Board::sample(const Vec2& p) const {
  Vec2 q = to_pixel(p);
  double u = std::clamp(q.x - 0.5, 0.0, width - 1.0), v = std::clamp(q.y - 0.5, 0.0, height - 1.0);
  int c0 = std::min(static_cast<int>(u), width - 1), r0 = std::min(static_cast<int>(v), height - 1);
  int c1 = std::min(c0 + 1, width - 1), r1 = std::min(r0 + 1, height - 1);
  double fu = u - c0, fv = v - r0;
  return (at(c0, r0) * (1 - fu) + at(c1, r0) * fu) * (1 - fv) + (at(c0, r1) * (1 - fu) + at(c1, r1) * fu) * fv;
}

Board board_from_image(const Image& img, const Stage& stage, double albedo) {
  if (img.empty()) throw Error("plan: the board image is empty");
  if (!(stage.x1 > stage.x0) || !(stage.y1 > stage.y0)) throw Error("plan: the stage needs X0 < X1 and Y0 < Y1");
  Board b;
  b.width = img.width;
  b.height = img.height;
  b.stage = stage;
  b.E.resize(img.size());
  for (size_t i = 0; i < img.size(); ++i) b.E[i] = luminance(img.pixels[i]) * M_PI / albedo;
  return b;
}

Board smooth_board(const Board& b, double sigma) {
  if (sigma <= 0) return b;
  const int rad = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> k(2 * rad + 1);
  double ks = 0;
  for (int i = -rad; i <= rad; ++i) ks += k[i + rad] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (auto& v : k) v /= ks;
  Board tmp = b, out = b;
  for (int r = 0; r < b.height; ++r)
    for (int c = 0; c < b.width; ++c) {
      double s = 0;
      for (int i = -rad; i <= rad; ++i) s += k[i + rad] * b.at(std::clamp(c + i, 0, b.width - 1), r);
      tmp.E[static_cast<size_t>(r) * b.width + c] = s;
    }
  for (int r = 0; r < b.height; ++r)
    for (int c = 0; c < b.width; ++c) {
      double s = 0;
      for (int i = -rad; i <= rad; ++i) s += k[i + rad] * tmp.at(c, std::clamp(r + i, 0, b.height - 1));
      out.E[static_cast<size_t>(r) * b.width + c] = s;
    }
  return out;
}

Board downsample_board(const Board& b, int max_size) {
  const int f = std::max(1, (std::max(b.width, b.height) + max_size - 1) / max_size);
  if (f == 1) return b;
  Board out;
  out.stage = b.stage;
  out.width = b.width / f;
  out.height = b.height / f;
  // Trailing pixels that do not fill a block are dropped; the stage mapping stays exact because the
  // dropped strip is at most f-1 pixels: rescale the stage edge to the covered part.
  out.stage.x1 = b.stage.x0 + (b.stage.x1 - b.stage.x0) * (out.width * f) / b.width;
  out.stage.y0 = b.stage.y1 - (b.stage.y1 - b.stage.y0) * (out.height * f) / b.height;
  out.E.assign(static_cast<size_t>(out.width) * out.height, 0.0);
  for (int r = 0; r < out.height; ++r)
    for (int c = 0; c < out.width; ++c) {
      double s = 0;
      for (int i = 0; i < f; ++i)
        for (int j = 0; j < f; ++j) s += b.at(c * f + j, r * f + i);
      out.E[static_cast<size_t>(r) * out.width + c] = s / (f * f);
    }
  return out;
}

namespace {

// Rasterises the Delaunay interpolant of `values` at `px` (board pixel coordinates) over the board's
// pixel centres and accumulates |interp - E|. Each pixel belongs to the first triangle (in CGAL's
// deterministic order) that contains its centre. Optionally keeps per-triangle error statistics
// (for the greedy insertion) and the interpolated image.
struct RasterStats {
  double error = 0, uncovered = 0;
  std::vector<Triangle> tris;
  std::vector<double> tri_error;
  std::vector<int> tri_worst;  // pixel index of the largest |error| in the triangle
  std::vector<double> tri_peak;  // that error
};

RasterStats rasterise(const Board& b, std::span<const Vec2> px, std::span<const double> values,
                      std::vector<int>& owner, bool per_triangle, std::vector<double>* image = nullptr) {
  RasterStats st;
  st.tris = delaunay_triangulate(px);
  owner.assign(b.E.size(), -1);
  if (per_triangle) {
    st.tri_error.assign(st.tris.size(), 0.0);
    st.tri_worst.assign(st.tris.size(), -1);
    st.tri_peak.assign(st.tris.size(), -1.0);
  }
  if (image) image->assign(b.E.size(), 0.0);
  for (size_t t = 0; t < st.tris.size(); ++t) {
    const Vec2 a = px[st.tris[t][0]], bb = px[st.tris[t][1]], c = px[st.tris[t][2]];
    const double area = (bb.x - a.x) * (c.y - a.y) - (bb.y - a.y) * (c.x - a.x);
    if (std::abs(area) < 1e-12) continue;
    const double inv = 1.0 / area;
    const double va = values[st.tris[t][0]], vb = values[st.tris[t][1]], vc = values[st.tris[t][2]];
    const int r0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y, bb.y, c.y}) - 0.5)));
    const int r1 = std::min(b.height - 1, static_cast<int>(std::floor(std::max({a.y, bb.y, c.y}) - 0.5)));
    const int c0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x, bb.x, c.x}) - 0.5)));
    const int c1 = std::min(b.width - 1, static_cast<int>(std::floor(std::max({a.x, bb.x, c.x}) - 0.5)));
    const double eps = -1e-9;
    for (int r = r0; r <= r1; ++r) {
      const double py = r + 0.5;
      for (int col = c0; col <= c1; ++col) {
        const double pxc = col + 0.5;
        const double l0 = ((bb.x - pxc) * (c.y - py) - (bb.y - py) * (c.x - pxc)) * inv;
        const double l1 = ((c.x - pxc) * (a.y - py) - (c.y - py) * (a.x - pxc)) * inv;
        const double l2 = 1 - l0 - l1;
        if (l0 < eps || l1 < eps || l2 < eps) continue;
        const size_t i = static_cast<size_t>(r) * b.width + col;
        if (owner[i] >= 0) continue;
        owner[i] = static_cast<int>(t);
        const double v = l0 * va + l1 * vb + l2 * vc;
        const double e = std::abs(v - b.E[i]);
        st.error += e;
        if (image) (*image)[i] = v;
        if (per_triangle) {
          st.tri_error[t] += e;
          if (e > st.tri_peak[t]) st.tri_peak[t] = e, st.tri_worst[t] = static_cast<int>(i);
        }
      }
    }
  }
  for (size_t i = 0; i < b.E.size(); ++i)
    if (owner[i] < 0) st.uncovered += b.E[i], st.error += b.E[i];
  return st;
}

double board_sum(const Board& b) { return std::accumulate(b.E.begin(), b.E.end(), 0.0); }

// The planner's objective on the working board: the values at the positions come from the denoised
// full-resolution board (what a probe there would measure, up to its own noise).
class Objective {
 public:
  Objective(const Board& work, const Board& values) : work_(work), values_(values) {}
  double operator()(const std::vector<Vec2>& px, RasterStats* keep = nullptr) {
    vals_.resize(px.size());
    for (size_t i = 0; i < px.size(); ++i) vals_[i] = values_.sample(work_.to_stage(px[i].x, px[i].y));
    RasterStats st = rasterise(work_, px, vals_, owner_, keep != nullptr);
    ++evaluations;
    double e = st.error;
    if (keep) *keep = std::move(st);
    return e;
  }
  const Board& work() const { return work_; }
  int evaluations = 0;

 private:
  const Board& work_;
  const Board& values_;
  std::vector<double> vals_;
  std::vector<int> owner_;
};

std::vector<Vec2> grid_px(int W, int H, int nx, int ny) {
  std::vector<Vec2> out;
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix)
      out.push_back({static_cast<double>(W) * ix / (nx - 1), static_cast<double>(H) * (ny - 1 - iy) / (ny - 1)});
  return out;
}

// Positions closer than this (working pixels) are refused: a duplicate is invisible to the
// triangulation (and so to the objective) but a wasted probe and an invalid manifest.
constexpr double kMinSeparation = 1.0;

bool too_close(const std::vector<Vec2>& pts, const Vec2& q, size_t skip, double d) {
  for (size_t j = 0; j < pts.size(); ++j)
    if (j != skip && std::abs(pts[j].x - q.x) < d && std::abs(pts[j].y - q.y) < d && length(pts[j] - q) < d)
      return true;
  return false;
}

bool is_corner(const Vec2& p, int W, int H) {
  return (p.x == 0 || p.x == W) && (p.y == 0 || p.y == H);
}

// Adds positions one at a time until `count`: each step tries the worst-interpolated pixel of the
// `k` triangles with the largest error (and of the triangles holding the largest single errors) and
// keeps the insertion that lowers the objective most.
void greedy_fill(Objective& J, std::vector<Vec2>& pts, int count, int k) {
  const Board& w = J.work();
  while (static_cast<int>(pts.size()) < count) {
    RasterStats st;
    J(pts, &st);
    std::vector<int> order(st.tris.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<int> cand;
    auto add_top = [&](auto key, int limit) {
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) > key(b); });
      for (int t : order) {
        if (static_cast<int>(cand.size()) >= limit) break;
        if (st.tri_worst[t] >= 0 && std::find(cand.begin(), cand.end(), st.tri_worst[t]) == cand.end())
          cand.push_back(st.tri_worst[t]);
      }
    };
    add_top([&](int t) { return st.tri_error[t]; }, k);
    // and half as many again from the largest single errors
    add_top([&](int t) { return st.tri_peak[t]; }, static_cast<int>(cand.size()) + std::max(1, k / 2));
    if (cand.empty()) break;
    bool any = false;
    double best = std::numeric_limits<double>::infinity();
    Vec2 best_p;
    for (int i : cand) {
      Vec2 p((i % w.width) + 0.5, (i / w.width) + 0.5);
      if (too_close(pts, p, pts.size(), 1e-9)) continue;
      pts.push_back(p);
      double e = J(pts);
      pts.pop_back();
      if (e < best) best = e, best_p = p, any = true;
    }
    if (!any) {
      // Every candidate coincides with a position (a board without error left): the centroid of the
      // largest triangle, which never does.
      double area = -1;
      for (const auto& t : st.tris) {
        const Vec2 a = pts[t[0]], b = pts[t[1]], c = pts[t[2]];
        double ar = std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
        if (ar > area) area = ar, best_p = Vec2((a.x + b.x + c.x) / 3, (a.y + b.y + c.y) / 3);
      }
      if (area <= 0) break;
    }
    pts.push_back(best_p);
  }
}

// Pattern search: each non-corner position tries 8 moves (edge positions: the 2 along their edge) at
// a step that halves when no move helps; first improvement wins, in position order (deterministic).
double refine(Objective& J, std::vector<Vec2>& pts, double step0, double step_min) {
  const Board& w = J.work();
  const int W = w.width, H = w.height;
  double cur = J(pts);
  static const int dirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
  for (double h = step0; h >= step_min; h *= 0.5) {
    for (int pass = 0; pass < 4; ++pass) {
      bool improved = false;
      for (size_t i = 0; i < pts.size(); ++i) {
        const Vec2 p = pts[i];
        if (is_corner(p, W, H)) continue;
        const bool on_x = p.x == 0 || p.x == W, on_y = p.y == 0 || p.y == H;
        for (const auto& d : dirs) {
          if (on_x && d[0] != 0) continue;  // stays on its vertical edge
          if (on_y && d[1] != 0) continue;
          Vec2 q(std::clamp(p.x + h * d[0], 0.0, double(W)), std::clamp(p.y + h * d[1], 0.0, double(H)));
          if (is_corner(q, W, H) || (q.x == p.x && q.y == p.y) || too_close(pts, q, i, kMinSeparation)) continue;
          pts[i] = q;
          double e = J(pts);
          if (e < cur - 1e-12 * std::abs(cur)) {
            cur = e;
            improved = true;
            break;
          }
          pts[i] = p;
        }
      }
      if (!improved) break;
    }
  }
  return cur;
}

}  // namespace

std::vector<double> interpolate_over_board(const Board& board, std::span<const Vec2> positions,
                                           std::span<const double> values) {
  std::vector<Vec2> px;
  for (const auto& p : positions) px.push_back(board.to_pixel(p));
  std::vector<int> owner;
  std::vector<double> img;
  rasterise(board, px, values, owner, false, &img);
  return img;
}

double stage_irradiance_error(const Board& board, std::span<const Vec2> positions, std::span<const double> values) {
  if (positions.size() != values.size()) throw Error("stage_irradiance_error: one value per position");
  std::vector<Vec2> px;
  for (const auto& p : positions) px.push_back(board.to_pixel(p));
  std::vector<int> owner;
  RasterStats st = rasterise(board, px, values, owner, false);
  double s = board_sum(board);
  return s > 0 ? st.error / s : 0.0;
}

std::vector<Vec2> grid_plan(const Stage& stage, int count) {
  int n = std::max(2, static_cast<int>(std::lround(std::sqrt(static_cast<double>(count)))));
  int m = std::max(2, (count + n - 1) / n);
  std::vector<Vec2> out;
  for (int iy = 0; iy < m; ++iy)
    for (int ix = 0; ix < n; ++ix)
      out.push_back({stage.x0 + (stage.x1 - stage.x0) * ix / (n - 1), stage.y0 + (stage.y1 - stage.y0) * iy / (m - 1)});
  return out;
}

PlanResult plan_positions(const Board& board, const PlanOptions& opts) {
  if (opts.count < 4) throw Error("plan: --count must be at least 4 (the stage's corners)");
  if (board.width < 2 || board.height < 2) throw Error("plan: the board image must be at least 2x2 pixels");
  const Board values = smooth_board(board, opts.smoothing_px);
  const Board work = downsample_board(values, opts.work_size);
  Objective J(work, values);
  const int W = work.width, H = work.height;
  const double total = board_sum(work);
  auto to_stage = [&](const std::vector<Vec2>& px) {
    std::vector<Vec2> out;
    for (const auto& p : px) {
      Vec2 s = work.to_stage(p.x, p.y);
      // Snap edge positions onto the full stage (the working board may drop a trailing strip).
      if (p.x == W) s.x = board.stage.x1;
      if (p.y == H) s.y = board.stage.y0;
      out.push_back(s);
    }
    return out;
  };
  PlanResult res;
  if (opts.method == PlanMethod::Grid) {
    res.positions = grid_plan(board.stage, opts.count);
    res.method = "grid";
  } else {
    // Greedy from a coarse grid (about a quarter of the positions).
    const int m = std::max(2, static_cast<int>(std::floor(std::sqrt(opts.count / 4.0))));
    std::vector<Vec2> greedy = grid_px(W, H, m, m);
    greedy_fill(J, greedy, opts.count, opts.candidates);
    if (opts.method == PlanMethod::Greedy) {
      res.positions = to_stage(greedy);
      res.method = "greedy";
    } else {
      const double spacing = std::sqrt(static_cast<double>(W) * H / opts.count);
      double e_greedy = refine(J, greedy, spacing / 3, 0.25);
      // The regular grid that fits in N, topped up greedily, then the same search.
      const int n = std::max(2, static_cast<int>(std::floor(std::sqrt(static_cast<double>(opts.count)))));
      std::vector<Vec2> grid = grid_px(W, H, n, n);
      greedy_fill(J, grid, opts.count, opts.candidates);
      double e_grid = refine(J, grid, spacing / 3, 0.25);
      const bool g = e_greedy <= e_grid;
      res.positions = to_stage(g ? greedy : grid);
      res.method = g ? "adaptive (greedy start)" : "adaptive (grid start)";
    }
  }
  // Corners first, then the rest in a stable order (row-major by y descending, then x).
  std::stable_sort(res.positions.begin(), res.positions.end(), [&](const Vec2& a, const Vec2& b) {
    auto corner = [&](const Vec2& p) {
      return (p.x == board.stage.x0 || p.x == board.stage.x1) && (p.y == board.stage.y0 || p.y == board.stage.y1);
    };
    if (corner(a) != corner(b)) return corner(a);
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  });
  std::vector<double> v;
  for (const auto& p : res.positions) v.push_back(values.sample(p));
  res.board_error = stage_irradiance_error(values, res.positions, v);
  (void)total;
  return res;
}

Image plan_preview(const Board& board, std::span<const Vec2> positions, std::span<const Vec2> compare, int min_size) {
  const int f = std::max(1, (min_size + std::max(board.width, board.height) - 1) / std::max(board.width, board.height));
  Image img(board.width * f, board.height * f);
  std::vector<double> sorted = board.E;
  std::sort(sorted.begin(), sorted.end());
  const double white = std::max(1e-12, sorted[static_cast<size_t>(0.99 * (sorted.size() - 1))]);
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      float v = static_cast<float>(std::min(1.0, 0.8 * board.at(c / f, r / f) / white));
      img.at(c, r) = Rgb(v);
    }
  const int rad = std::max(3, std::max(img.width, img.height) / 110);
  auto draw = [&](const Vec2& p, Rgb colour, bool ring) {
    Vec2 q = board.to_pixel(p);
    const double cx = q.x * f, cy = q.y * f;
    for (int r = static_cast<int>(cy) - rad - 2; r <= static_cast<int>(cy) + rad + 2; ++r)
      for (int c = static_cast<int>(cx) - rad - 2; c <= static_cast<int>(cx) + rad + 2; ++c) {
        if (r < 0 || c < 0 || r >= img.height || c >= img.width) continue;
        double d = std::hypot(c + 0.5 - cx, r + 0.5 - cy);
        if (ring) {
          if (std::abs(d - rad) < 1.0) img.at(c, r) = colour;
        } else if (d <= rad) {
          img.at(c, r) = colour;
        } else if (d <= rad + 1.5) {
          img.at(c, r) = Rgb(0.0f);
        }
      }
  };
  for (const auto& p : compare) draw(p, Rgb(0.1f, 0.8f, 1.0f), true);
  for (const auto& p : positions) draw(p, Rgb(1.0f, 0.15f, 0.1f), false);
  return img;
}

}  // namespace pf
