#include "occluders/occluder_builder.h"
#include "core/nearest_probe_index.h"

#include <boost/math/distributions/students_t.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/progress.h"

namespace pf {

namespace {

// Opacity ramp (step 2 of the header): a pixel 1/4 darker than the background is still clear (render
// noise, the background's own shading), one 3/4 darker is an occluder.
constexpr double kClearDarkening = 0.25, kOpaqueDarkening = 0.75;
constexpr double kBackgroundQuantile = 0.75;
// Views closer than this to the capture plane's horizon do not vote (their pixels are a few rows
// wide and see the walls edge-on).
constexpr double kMinElevationSin = 0.087;  // 5 degrees
// A sample whose view crosses the layer with at least this transmittance is clear.
constexpr float kClear = 0.9f;
// The sweeps' candidate heights: evenly from the lowest to the highest fraction of the light's height.
constexpr double kBottomHeight = 0.04, kHeightSpan = 0.92, kTopHeight = kBottomHeight + kHeightSpan;
std::vector<double> candidate_heights(double light_height, int n) {
  std::vector<double> hs;
  for (int k = 0; k < n; ++k) hs.push_back(light_height * (kBottomHeight + kHeightSpan * k / std::max(1, n - 1)));
  return hs;
}
// Silhouettes (cue 2) are trusted when the median blocked view is at most half as bright as the
// background behind it (blocked_view_contrast).
constexpr double kTrustedContrast = 0.5;

// Step 1: per world direction (the capture's own pixel grid), the quantile over probes. A pixel is
// computed the first time a lookup needs it: cue (a) alone reads a few hundred, and the
// silhouettes' sweep the directions around its light, not the whole sky (at 2048x1024 that is a
// million pixels of 196 probes each). A pixel's value does not depend on which thread computes it
// (two may, and store the same).
class Background {
 public:
  explicit Background(const Capture& cap) : cap_(&cap), v_(static_cast<size_t>(cap.width()) * cap.height()) {
    for (auto& x : v_) x.store(kUnknown, std::memory_order_relaxed);
  }
  // luminance(cap.map.lookup_xy(background image, x, y)): the same arithmetic on one channel.
  double luminance_at(double x, double y) const {
    const SphereMap::Taps t = cap_->map.taps(x, y);
    const float a = pixel(t.x0, t.y0), b = pixel(t.x1, t.y0), c = pixel(t.x0, t.y1), d = pixel(t.x1, t.y1);
    return luminance(Rgb((a * (1 - t.tx) + b * t.tx) * (1 - t.ty) + (c * (1 - t.tx) + d * t.tx) * t.ty));
  }
  // The pixels luminance_at(x, y) reads, for each (x, y), computed now a probe at a time. Why: a
  // pixel computed alone reads every probe, and a probe in a scratch file maps a 2 MB folio for
  // it, so the silhouette test's pixels held 670 MB of 200 probes at once; probe by probe, each
  // probe's pages go back once its values are read. The same values as computing them one by one.
  void prefetch(const std::vector<Vec2>& xys) const;

 private:
  static constexpr float kUnknown = -1.0f;  // luminances are >= 0 (the loader clamps)
  float pixel(int c, int r) const {
    std::atomic<float>& slot = v_[static_cast<size_t>(r) * cap_->width() + c];
    float v = slot.load(std::memory_order_relaxed);
    if (v == kUnknown) slot.store(v = compute(c, r), std::memory_order_relaxed);
    return v;
  }
  // Pixel (c, r)'s direction, when it has a background to compute (not off the map or below the
  // capture plane, whose background is 0).
  std::optional<Vec3> direction(int c, int r) const {
    if (!cap_->map.pixel_valid(c, r)) return std::nullopt;
    const Vec3 w = cap_->map.pixel_direction(c, r);
    if (dot(w, cap_->plane.normal) < 0) return std::nullopt;
    return w;
  }
  // Probe j's luminance along w; xy is w's image coordinates (shared by the unrotated probes).
  float probe_value(size_t j, const Vec3& w, Vec2 xy) const {
    const Probe& p = cap_->probes[j];
    return luminance(p.rotated ? p.lookup(cap_->map, w) : cap_->map.lookup_xy(p.image, xy.x, xy.y));
  }
  static float quantile(float* v, size_t n) {
    float* k = v + static_cast<long>(kBackgroundQuantile * (n - 1));
    std::nth_element(v, k, v + n);
    return *k;
  }
  float compute(int c, int r) const {
    const std::optional<Vec3> w = direction(c, r);
    if (!w) return 0.0f;
    const Vec2 xy = cap_->map.coordinates(*w);
    thread_local std::vector<float> v;  // one buffer a thread, not an allocation a pixel
    v.resize(cap_->probes.size());
    for (size_t j = 0; j < cap_->probes.size(); ++j) v[j] = probe_value(j, *w, xy);
    return quantile(v.data(), v.size());
  }
  const Capture* cap_;
  mutable std::vector<std::atomic<float>> v_;
};

void Background::prefetch(const std::vector<Vec2>& xys) const {
  const Capture& cap = *cap_;
  const size_t W = static_cast<size_t>(cap.width()), P = cap.probes.size();
  std::vector<size_t> todo;  // unknown pixels, each once, ascending
  for (Vec2 q : xys) {
    const SphereMap::Taps t = cap.map.taps(q.x, q.y);
    for (auto [c, r] : {std::pair(t.x0, t.y0), std::pair(t.x1, t.y0), std::pair(t.x0, t.y1), std::pair(t.x1, t.y1)})
      if (v_[static_cast<size_t>(r) * W + c].load(std::memory_order_relaxed) == kUnknown)
        todo.push_back(static_cast<size_t>(r) * W + c);
  }
  std::sort(todo.begin(), todo.end());
  todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
  std::vector<std::optional<Vec3>> ws(todo.size());
  std::vector<Vec2> at(todo.size());
  for (size_t k = 0; k < todo.size(); ++k)
    if ((ws[k] = direction(static_cast<int>(todo[k] % W), static_cast<int>(todo[k] / W)))) at[k] = cap.map.coordinates(*ws[k]);
  std::vector<float> vals(todo.size() * P);  // pixel-major: a pixel's values over the probes together
  tbb::parallel_for(size_t(0), P, [&](size_t j) {
    for (size_t k = 0; k < todo.size(); ++k)
      if (ws[k]) vals[k * P + j] = probe_value(j, *ws[k], at[k]);
    cap.probes[j].image.release_pages();
  });
  tbb::parallel_for(size_t(0), todo.size(), [&](size_t k) {
    v_[todo[k]].store(ws[k] ? quantile(&vals[k * P], P) : 0.0f, std::memory_order_relaxed);
  });
}

struct Grid {
  Vec2 origin;
  double cell = 1;
  int nx = 0, ny = 0;
  Vec2 centre(int i, int j) const { return Vec2(origin.x + (i + 0.5) * cell, origin.y + (j + 0.5) * cell); }
};

// The cells [i0, i1) x [j0, j1) of a grid that a computation visits; the others stay as they are.
struct Window {
  int i0 = 0, i1 = 0, j0 = 0, j1 = 0;
  static Window all(const Grid& g) { return {0, g.nx, 0, g.ny}; }
};

struct CellStat {
  double sum = 0, sum2 = 0;
  int n = 0;
};

// Cue (a)'s cut between a lit and a blocked view, per point of the light's plane (its frame): half
// the median over the probes of the luminance they see at that point, at least the split's
// threshold. A view's bilinear luminance falls through half the light's as an occluder's edge crosses
// the pixel's centre; with the split's threshold (a few percent of the light) as the cut a view stayed
// lit until the edge covered nearly all of it, which shrank every opaque region by about a pixel's
// footprint. Per point and not one figure per light: a cluster may join lights of different
// brightness, or a light may be brighter at its centre (docs/occluders.md).
struct LitCut {
  Vec2 lo;
  double cell = 1;
  int nx = 0, ny = 0;
  std::vector<float> cut;
  double threshold = 0;
  double at(Vec2 q) const {
    const int i = static_cast<int>(std::floor((q.x - lo.x) / cell)), j = static_cast<int>(std::floor((q.y - lo.y) / cell));
    if (i < 0 || j < 0 || i >= nx || j >= ny) return threshold;
    return cut[static_cast<size_t>(j) * nx + i];
  }
};

// What the sweep needs of one cluster.
struct Sweep {
  const Capture* cap = nullptr;
  const Background* background = nullptr;
  const DirectLight* direct = nullptr;
  int cluster = -1;
  double threshold = 0;          // the split's direct luminance
  LitCut lit;                    // cue (a): a view into the support is lit at lit.at(point) or above
  bool silhouettes = true;       // cue 2 (darkness against the background) is trusted for this light
  int neighbours = 9;
  double pixel = 0;              // one probe pixel's angle (radians)
  Vec3 light;                    // the cluster's position
  std::vector<Vec3> extent;      // its hull polygon (world)
  Vec2 support_lo, support_hi;   // the bounding box of its points (its frame)
  std::vector<Vec2> probe_xy;
  NearestProbeIndex nearest_probes;  // over probe_xy (the neighbour rasters' index)
  double spacing = 0;            // median distance of a probe to its nearest neighbour
  Vec2 region_lo, region_hi;     // the region on the capture plane the shadows are wanted for

  // Cue 2: how much darker than the background probe j sees along w. The background is in world
  // directions in the probes' projection: for an unrotated probe one set of image coordinates serves
  // both lookups (the sweep's largest cost after the neighbour search).
  float darkness(size_t j, const Vec3& w) const {
    const Probe& pr = cap->probes[j];
    const Vec2 xy = cap->map.coordinates(w);
    const double y = luminance(pr.rotated ? pr.lookup(cap->map, w) : cap->map.lookup_xy(pr.image, xy.x, xy.y));
    const double b = background->luminance_at(xy.x, xy.y);
    if (!(b > 0)) return 0.0f;
    const double a = (1 - y / b - kClearDarkening) / (kOpaqueDarkening - kClearDarkening);
    return static_cast<float>(std::clamp(a, 0.0, 1.0));
  }
  // Inside the cluster's support by a pixel's footprint r on its plane: the support is the hull of
  // pixel centres grown by half a pixel, so its rim holds views that never saw the emitter.
  bool inside_support(Vec2 q, double r) const {
    // The support lies within its points' bounding box: most views miss it by far (1e-6 mm of
    // slack for the locator's tolerance on the hull's edges).
    if (q.x + r < support_lo.x - 1e-6 || q.x - r > support_hi.x + 1e-6 || q.y + r < support_lo.y - 1e-6 ||
        q.y - r > support_hi.y + 1e-6)
      return false;
    for (Vec2 o : {Vec2(r, 0), Vec2(-r, 0), Vec2(0, r), Vec2(0, -r)})
      if (!direct->locate(cluster, q + o)) return false;
    return true;
  }
  // Corner k (bit 0: x high, bit 1: y high) of the support's bounding box grown by `grow`, in world.
  Vec3 support_corner(int k, double grow = 0) const {
    return direct->clusters()[cluster].frame.from_plane(
        Vec2((k & 1) ? support_hi.x + grow : support_lo.x - grow, (k & 2) ? support_hi.y + grow : support_lo.y - grow));
  }
  // The opacity probe j sees along w (from its position toward a point of a candidate layer), -1
  // when it says nothing. Cue 1: a view that continues into the light's support sees the light or
  // not (its direct pixels), exact. Cue 2 elsewhere, when trusted.
  float opacity(size_t j, const Vec3& w) const {
    const auto& c = direct->clusters()[cluster];
    const double t = c.frame.hit(cap->probes[j].position, w);
    if (t > 0) {
      const Vec2 q = c.frame.to_plane(cap->probes[j].position + w * t);
      if (inside_support(q, t * pixel)) return luminance(cap->probes[j].lookup(cap->map, w)) >= lit.at(q) ? 0.0f : 1.0f;
    }
    return silhouettes ? darkness(j, w) : -1.0f;
  }
  // The grid on the plane at height d holding every crossing of the segments from the region's
  // corners to the light's hull vertices, with cells of `cell` (enlarged to at most max_cells a side).
  Grid grid(double d, double cell, int max_cells) const {
    const auto& pl = cap->plane;
    Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
    for (int k = 0; k < 4; ++k) {
      const Vec2 s((k & 1) ? region_hi.x : region_lo.x, (k & 2) ? region_hi.y : region_lo.y);
      for (const auto& e : extent) {
        const double he = dot(e - pl.origin, pl.normal);
        const Vec2 q = s + (pl.to_plane(e) - s) * (d / he);
        lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
      }
    }
    Grid g;
    g.cell = std::max({cell, (hi.x - lo.x) / max_cells, (hi.y - lo.y) / max_cells});
    g.nx = std::max(1, static_cast<int>(std::ceil((hi.x - lo.x) / g.cell)));
    g.ny = std::max(1, static_cast<int>(std::ceil((hi.y - lo.y) / g.cell)));
    g.origin = lo;
    return g;
  }

  // Step 3: the opacity the probes nearest to the cell's shadow (where the light line through the
  // cell meets the capture plane) see through every cell of the plane at height d. A fixed number
  // of probes per cell keeps the agreement comparable between heights. The neighbours come from nb
  // (all probes, or one fold of the cross-validated sweep); cells outside the window gather nothing.
  // reach (optional, cue (a) alone): cells marked 0 hold no view into the support and are skipped.
  std::vector<CellStat> gather(double d, const Grid& g, const Window& win, const NearestProbeRaster& nb,
                               const std::vector<char>* reach = nullptr) const {
    const auto& pl = cap->plane;
    const double hl = dot(light - pl.origin, pl.normal);
    const Vec2 lq = pl.to_plane(light);
    std::vector<CellStat> st(static_cast<size_t>(g.nx) * g.ny);
    tbb::parallel_for(win.j0, win.j1, [&](int j) {
      std::vector<std::pair<double, size_t>> near;
      for (int i = win.i0; i < win.i1; ++i) {
        if (reach && !(*reach)[static_cast<size_t>(j) * g.nx + i]) continue;
        const Vec2 qc = g.centre(i, j);
        const Vec3 q = pl.from_plane(qc, d);
        const Vec2 s = lq + (qc - lq) * (hl / (hl - d));
        nb.nearest(s, &near);
        CellStat& cs = st[static_cast<size_t>(j) * g.nx + i];
        for (size_t n = 0; n < near.size(); ++n) {
          const size_t p = near[n].second;
          const Vec3 v = normalize(q - cap->probes[p].position);
          if (dot(v, pl.normal) < kMinElevationSin) continue;
          const float a = opacity(p, v);
          if (a < 0) continue;
          cs.sum += a, cs.sum2 += a * a, ++cs.n;
        }
      }
    });
    return st;
  }
};

// Cue 2 is trusted when what hides the light is darker than what lies behind it: over every view of
// a representative point that a probe sees blocked (not a direct pixel), the median of the pixel's
// luminance over the background's. A grey plate lit from below by the floor, seen against a ceiling
// lit the same way, is no darker than the ceiling: its silhouettes would be noise. The fraction of
// blocked views is returned too (no blocked view: nothing to reconstruct the cue from).
std::pair<double, int> blocked_view_contrast(const Sweep& sw) {
  const auto& c = sw.direct->clusters()[sw.cluster];
  const auto& map = sw.cap->map;
  std::vector<double> ratio;
  std::vector<Vec3> targets{c.position};
  for (const auto& e : c.extent) targets.push_back(c.position + (e - c.position) * 0.5);
  // Probe by probe (the median does not depend on the order), each probe's pages given back once
  // its views are read, the background of every view computed first, a probe at a time.
  if (probes_spilled(*sw.cap)) {
    std::vector<Vec2> xys;
    for (const auto& pr : sw.cap->probes)
      for (const auto& y : targets) xys.push_back(map.coordinates(normalize(y - pr.position)));
    sw.background->prefetch(xys);
  }
  for (const auto& pr : sw.cap->probes) {
    for (const auto& y : targets) {
      const Vec3 w = normalize(y - pr.position);
      // Blocked: no direct pixel in the 3x3 pixels around the view (a light smaller than a pixel
      // lights one pixel, not necessarily the nearest to its centre's direction).
      const Vec2 xy = map.coordinates(pr.rotated ? pr.world_from_camera.transposed() * w : w);
      const int c0 = static_cast<int>(std::floor(xy.x)), r0 = static_cast<int>(std::floor(xy.y));
      bool lit = false;
      for (int dr = -1; dr <= 1 && !lit; ++dr)
        for (int dc = -1; dc <= 1 && !lit; ++dc) {
          const int rr = std::clamp(r0 + dr, 0, map.height() - 1), cc = (c0 + dc + map.width()) % map.width();
          lit = luminance(pr.image.at(cc, rr)) >= sw.threshold;
        }
      if (lit) continue;
      const Vec2 bxy = map.coordinates(w);
      const double b = sw.background->luminance_at(bxy.x, bxy.y);
      if (b > 0) ratio.push_back(luminance(pr.lookup(map, w)) / b);
    }
    pr.image.release_pages();
  }
  if (ratio.empty()) return {1.0, 0};
  auto m = ratio.begin() + static_cast<long>(ratio.size() / 2);
  std::nth_element(ratio.begin(), m, ratio.end());
  return {*m, static_cast<int>(ratio.size())};
}

// The median over the probes of their distance to y (at least one probe).
double median_probe_distance(const Capture& cap, const Vec3& y) {
  std::vector<double> dist;
  dist.reserve(cap.probes.size());
  for (const auto& p : cap.probes) dist.push_back(length(y - p.position));
  std::nth_element(dist.begin(), dist.begin() + static_cast<long>(dist.size() / 2), dist.end());
  return dist[dist.size() / 2];
}

// The cut on a grid over the support's bounding box, half a pixel's footprint (at the median probe's
// distance) a cell, at most kLitCutCells a side.
constexpr int kLitCutCells = 64;
LitCut lit_cut(const Sweep& sw) {
  const auto& c = sw.direct->clusters()[sw.cluster];
  LitCut lc;
  lc.threshold = sw.threshold;
  const Vec2 size = sw.support_hi - sw.support_lo;
  const double footprint = sw.pixel * median_probe_distance(*sw.cap, c.position);
  lc.cell = std::max({0.5 * footprint, size.x / kLitCutCells, size.y / kLitCutCells, 1e-6});
  lc.nx = std::max(1, static_cast<int>(std::ceil(size.x / lc.cell)));
  lc.ny = std::max(1, static_cast<int>(std::ceil(size.y / lc.cell)));
  lc.lo = sw.support_lo;
  lc.cut.assign(static_cast<size_t>(lc.nx) * lc.ny, static_cast<float>(sw.threshold));
  tbb::parallel_for(0, lc.ny, [&](int j) {
    std::vector<double> lum(sw.cap->probes.size());
    for (int i = 0; i < lc.nx; ++i) {
      const Vec3 y = c.frame.from_plane(Vec2(lc.lo.x + (i + 0.5) * lc.cell, lc.lo.y + (j + 0.5) * lc.cell));
      for (size_t p = 0; p < lum.size(); ++p)
        lum[p] = luminance(sw.cap->probes[p].lookup(sw.cap->map, normalize(y - sw.cap->probes[p].position)));
      auto m = lum.begin() + static_cast<long>(lum.size() / 2);
      std::nth_element(lum.begin(), m, lum.end());
      lc.cut[static_cast<size_t>(j) * lc.nx + i] = static_cast<float>(std::max(sw.threshold, 0.5 * *m));
    }
  });
  return lc;
}

double median_spacing(const std::vector<Vec2>& xy) {
  std::vector<double> nn;
  for (size_t i = 0; i < xy.size(); ++i) {
    double best = INFINITY;
    for (size_t j = 0; j < xy.size(); ++j)
      if (j != i) best = std::min(best, dot(xy[j] - xy[i], xy[j] - xy[i]));
    if (std::isfinite(best)) nn.push_back(std::sqrt(best));
  }
  if (nn.empty()) return 0;
  std::nth_element(nn.begin(), nn.begin() + static_cast<long>(nn.size() / 2), nn.end());
  return nn[nn.size() / 2];
}

// Agreement of the probes over a grid: sum of mean^2 / sum of mean of squares (cells seen by two
// probes or more). Serial sum in cell order: the same value for any thread count.
double consensus(const std::vector<CellStat>& st) {
  double num = 0, den = 0;
  for (const auto& s : st) {
    if (s.n < 2) continue;
    const double m = s.sum / s.n;
    num += m * m, den += s.sum2 / s.n;
  }
  return den > 0 ? num / den : 0;
}

// Cells no probe looked through (between the views that continue into a small light when only those
// count) take the mean of their known 8-neighbours, pass by pass, for as many passes as the probe
// spacing is cells wide on the layer; what stays unknown is clear.
void fill_gaps(const Grid& g, int passes, std::vector<float>* t, const Window& win) {
  auto inside = [&](int a, int b) { return a >= win.i0 && b >= win.j0 && a < win.i1 && b < win.j1; };
  auto known = [&](int a, int b) { return (*t)[static_cast<size_t>(b) * g.nx + a] >= 0; };
  // A pass changes only the frontier (unknown cells with a known neighbour), so each pass visits
  // that and not the whole window; every value is the same as a full pass's.
  std::vector<int> frontier, next;
  std::vector<char> queued(t->size(), 0);
  auto queue_unknown_neighbours = [&](int i, int j, std::vector<int>* out) {
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const int a = i + di, b = j + dj;
        if (!inside(a, b) || known(a, b)) continue;
        const size_t c = static_cast<size_t>(b) * g.nx + a;
        if (!queued[c]) queued[c] = 1, out->push_back(static_cast<int>(c));
      }
  };
  for (int j = win.j0; j < win.j1; ++j)
    for (int i = win.i0; i < win.i1; ++i)
      if (known(i, j)) queue_unknown_neighbours(i, j, &frontier);
  std::vector<float> value;
  for (int pass = 0; pass < passes && !frontier.empty(); ++pass) {
    value.clear();
    for (int c : frontier) {
      const int i = c % g.nx, j = c / g.nx;
      double sum = 0;
      int n = 0;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di)
          if (inside(i + di, j + dj) && known(i + di, j + dj)) sum += (*t)[static_cast<size_t>(j + dj) * g.nx + i + di], ++n;
      value.push_back(static_cast<float>(sum / n));
    }
    for (size_t k = 0; k < frontier.size(); ++k) (*t)[frontier[k]] = value[k];
    next.clear();
    for (int c : frontier) queue_unknown_neighbours(c % g.nx, c / g.nx, &next);
    frontier.swap(next);
  }
}

// Cue (a) alone (the occluders are no darker than what is behind them): every probe's views into the
// light's support, on a grid of a quarter pixel's footprint on the light's plane, each with what the
// probe sees that way (1 blocked, 0 lit). Serial per probe: the same list for any thread count.
struct SupportView {
  Vec3 w;
  float a;
};
std::vector<std::vector<SupportView>> support_views(const Sweep& sw) {
  const auto& c = sw.direct->clusters()[sw.cluster];
  const auto& pl = sw.cap->plane;
  Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const auto& e : sw.extent) {
    const Vec2 q = c.frame.to_plane(e);
    lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
  }
  std::vector<std::vector<SupportView>> out(sw.cap->probes.size());
  tbb::parallel_for(size_t(0), out.size(), [&](size_t j) {
    const auto& pr = sw.cap->probes[j];
    const double r = length(c.position - pr.position) * sw.pixel, step = 0.25 * r;
    if (!(step > 0)) return;
    for (double y = lo.y + 0.5 * step; y < hi.y; y += step)
      for (double x = lo.x + 0.5 * step; x < hi.x; x += step) {
        if (!sw.inside_support(Vec2(x, y), r)) continue;
        const Vec3 w = normalize(c.frame.from_plane(Vec2(x, y)) - pr.position);
        if (dot(w, pl.normal) < kMinElevationSin) continue;
        out[j].push_back({w, luminance(pr.lookup(sw.cap->map, w)) >= sw.lit.at(Vec2(x, y)) ? 0.0f : 1.0f});
      }
  });
  return out;
}

// The neighbour raster for the active set: over the region the shadows are wanted for, grown by the
// light's extent and a spacing (the shadow points of every height's grid; others go to the index),
// at a quarter of the probe spacing a cell.
NearestProbeRaster neighbour_raster(const Sweep& sw, std::vector<char> active) {
  const auto& pl = sw.cap->plane;
  Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const auto& e : sw.extent) {
    const Vec2 q = pl.to_plane(e);
    lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
  }
  const Vec2 grow = hi - lo + Vec2(sw.spacing, sw.spacing);
  const size_t k = std::min<size_t>(sw.neighbours, sw.probe_xy.size());
  return NearestProbeRaster(sw.nearest_probes, k, std::move(active), sw.region_lo - grow, sw.region_hi + grow,
                            0.25 * sw.spacing);
}

// Cue (a) alone: only cells on a probe's view into the light's support gather an opacity, and all of
// them lie within the bounding box of the crossings of the segments from every probe to the corners
// of the support's bounding box (a central projection keeps the support inside their hull). The gap
// filling moves a value one cell per pass, so the cells within `passes` of that box hold all that
// the predictions (views into the support, inside the box) read; cells beyond it would stay unknown
// or only ever feed cells further out.
Window support_window(const Sweep& sw, const Grid& g, double d, int passes) {
  const auto& pl = sw.cap->plane;
  Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const auto& pr : sw.cap->probes) {
    const double ho = dot(pr.position - pl.origin, pl.normal);
    const Vec2 o = pl.to_plane(pr.position);
    for (int k = 0; k < 4; ++k) {
      const Vec3 e = sw.support_corner(k);
      const double he = dot(e - pl.origin, pl.normal);
      const Vec2 q = o + (pl.to_plane(e) - o) * ((d - ho) / (he - ho));
      lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
    }
  }
  auto cell = [&](double v, double o, int n, int grow) {
    const double c = std::floor((v - o) / g.cell) + grow;
    return static_cast<int>(std::clamp(c, 0.0, static_cast<double>(n)));
  };
  const int m = passes + 2;
  Window w{cell(lo.x, g.origin.x, g.nx, -m), cell(hi.x, g.origin.x, g.nx, m + 1), cell(lo.y, g.origin.y, g.ny, -m),
           cell(hi.y, g.origin.y, g.ny, m + 1)};
  if (!(lo.x <= hi.x)) w = Window::all(g);  // no points (or not finite): not restricted
  return w;
}

// Cue (a) alone: the cells of the window whose centre some probe's view through it could carry into
// the support (a superset; on hard_plate about 7% of the window's cells hold such a view). A view
// counts when it crosses the support's bounding box grown by its pixel footprint r = t * pixel
// (inside_support), with t at most the distance to the farthest corner; so per probe the views that
// count pass through the central projection, from the probe onto the layer, of that box grown by a
// bound on r: inside the bounding box of its projected corners (convex, when every corner lies
// beyond the layer). Only the probes the gather takes neighbours from count (fold f of `fold`;
// empty: every probe). Any doubt (a corner not beyond the layer) marks the whole window.
std::vector<char> support_reach(const Sweep& sw, const Grid& g, double d, const Window& win,
                                const std::vector<char>& fold = {}, int f = 0) {
  const auto& pl = sw.cap->plane;
  std::vector<char> reach(static_cast<size_t>(g.nx) * g.ny, 0);
  auto mark = [&](int i0, int i1, int j0, int j1) {
    for (int j = std::max(j0, win.j0); j < std::min(j1, win.j1); ++j)
      for (int i = std::max(i0, win.i0); i < std::min(i1, win.i1); ++i) reach[static_cast<size_t>(j) * g.nx + i] = 1;
  };
  for (size_t p = 0; p < sw.cap->probes.size(); ++p) {
    if (!fold.empty() && fold[p] != f) continue;  // not one of the gather's neighbours
    const auto& pr = sw.cap->probes[p];
    const double ho = dot(pr.position - pl.origin, pl.normal);
    const Vec2 o = pl.to_plane(pr.position);
    double far = 0;
    for (int k = 0; k < 4; ++k) far = std::max(far, length(sw.support_corner(k) - pr.position));
    // r <= pixel * (far + grow * sqrt(2)) <= grow, as grow * (1 - 1.5 pixel) >= pixel * far.
    const double grow = sw.pixel * far / (1 - 1.5 * sw.pixel) + 1e-3;
    Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
    bool beyond = sw.pixel < 0.3 && d > ho;
    for (int k = 0; k < 4 && beyond; ++k) {
      const Vec3 e = sw.support_corner(k, grow);
      const double he = dot(e - pl.origin, pl.normal);
      beyond = he > d;
      const Vec2 q = o + (pl.to_plane(e) - o) * ((d - ho) / (he - ho));
      lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
    }
    if (!beyond || !(lo.x <= hi.x && lo.y <= hi.y)) {
      mark(win.i0, win.i1, win.j0, win.j1);
      return reach;
    }
    // The cells whose centre may lie in [lo, hi], with one cell of slack each side (mark clamps
    // them to the window; the clamp here only keeps the cast in range).
    auto cell = [&](double v, double org) {
      return static_cast<int>(std::clamp(std::floor((v - org) / g.cell), -2.0, 1e9));
    };
    mark(cell(lo.x, g.origin.x) - 1, cell(hi.x, g.origin.x) + 2, cell(lo.y, g.origin.y) - 1, cell(hi.y, g.origin.y) + 2);
  }
  return reach;
}

// Checkerboard folds of the probes: parity of their grid indices at the median spacing.
std::vector<char> checkerboard(const std::vector<Vec2>& xy, double spacing) {
  Vec2 lo(INFINITY, INFINITY);
  for (Vec2 q : xy) lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y));
  std::vector<char> f(xy.size());
  for (size_t j = 0; j < xy.size(); ++j)
    f[j] = static_cast<char>((std::lround((xy[j].x - lo.x) / spacing) + std::lround((xy[j].y - lo.y) / spacing)) & 1);
  return f;
}

// The cross-validated score of height d: the layer built (gather, T = 1 - mean, gaps filled) from
// one fold predicts the other fold's cue (a) opacities, squared error per view; both folds. Per
// probe: the layer's error and the no-layer prediction's (opacity 0 everywhere: the number of
// blocked views).
// Cells a side of a fold's layer (at a pixel's footprint, as the agreement sweep's grids).
constexpr int kCvMaxCells = 128;
struct CvScore {
  double err = 0, base = 0;
  std::vector<double> probe_err, probe_base;
};
CvScore cv_score(const Sweep& sw, const std::vector<char>& fold, const std::vector<NearestProbeRaster>& rasters,
                 const std::vector<std::vector<SupportView>>& views, double d, double H) {
  const auto& pl = sw.cap->plane;
  const Grid g = sw.grid(d, d * sw.pixel, kCvMaxCells);
  // One fold's probes are sqrt(2) spacings apart.
  const int passes = static_cast<int>(std::ceil(std::sqrt(2.0) * sw.spacing * (1 - d / H) / g.cell));
  const Window win = support_window(sw, g, d, passes);
  const size_t P = fold.size();
  CvScore cs;
  cs.probe_err.assign(P, 0), cs.probe_base.assign(P, 0);
  for (int f = 0; f < 2; ++f) {
    const std::vector<char> reach = support_reach(sw, g, d, win, fold, f);
    const auto st = sw.gather(d, g, win, rasters[f], &reach);
    std::vector<float> t(st.size(), -1.0f);
    for (size_t c = 0; c < st.size(); ++c)
      if (st[c].n >= 1) t[c] = static_cast<float>(1 - st[c].sum / st[c].n);
    fill_gaps(g, passes, &t, win);
    for (size_t p = 0; p < P; ++p) {
      if (fold[p] == f) continue;
      const Vec3 o = sw.cap->probes[p].position;
      const double ho = dot(o - pl.origin, pl.normal);
      double e = 0, b = 0;
      for (const auto& v : views[p]) {
        const Vec2 q = pl.to_plane(o + v.w * ((d - ho) / dot(v.w, pl.normal)));
        // The cell the view crosses; outside the grid or never filled: clear.
        const int i = static_cast<int>(std::floor((q.x - g.origin.x) / g.cell));
        const int jj = static_cast<int>(std::floor((q.y - g.origin.y) / g.cell));
        double pred = 0;
        if (i >= 0 && jj >= 0 && i < g.nx && jj < g.ny) {
          const float tv = t[static_cast<size_t>(jj) * g.nx + i];
          if (tv >= 0) pred = 1 - tv;
        }
        e += (pred - v.a) * (pred - v.a), b += v.a;
      }
      cs.probe_err[p] = e, cs.probe_base[p] = b;
    }
  }
  for (size_t p = 0; p < P; ++p) cs.err += cs.probe_err[p], cs.base += cs.probe_base[p];
  return cs;
}

// Paired test over probes of the no-layer error minus the layer's: mean / standard error.
double paired_t(const CvScore& s) {
  const size_t n = s.probe_err.size();
  if (n < 2) return 0;
  double m = 0, m2 = 0;
  for (size_t p = 0; p < n; ++p) {
    const double dd = s.probe_base[p] - s.probe_err[p];
    m += dd, m2 += dd * dd;
  }
  m /= n;
  const double var = (m2 - n * m * m) / (n - 1);
  return var > 0 ? m / std::sqrt(var / n) : (m > 0 ? INFINITY : 0);
}

// Acceptance of the cross-validated sweep (cue (a) alone). The layer must leave at most this
// fraction of the no-layer prediction's error, and its paired t over probes must be significant at
// a family-wise one-sided level of kCvFamilyAlpha over the sweep's heights (Bonferroni: the t is
// read at the height the sweep picked, the best of o.heights). With 81 probes and 48 heights the
// threshold is 3.68 (49 probes: 3.79, 169: 3.60). The null runs (scenes without occluders, several
// seeds, docs/occluders.md) confirm it: their largest t is below it.
constexpr double kCvMaxErrorRatio = 0.5, kCvFamilyAlpha = 0.01;
double cv_min_t(size_t probes, int heights) {
  if (probes < 3) return INFINITY;
  const boost::math::students_t dist(static_cast<double>(probes - 1));
  return boost::math::quantile(boost::math::complement(dist, kCvFamilyAlpha / std::max(1, heights)));
}

// The sweep's best height hs[k] moved to the vertex of the parabola through its neighbours' scores
// v (at most half a step), when the curvature says k is a maximum (or a minimum).
double refined_height(const std::vector<double>& hs, const std::vector<double>& v, int k, bool maximum) {
  double h = hs[k];
  if (k > 0 && k + 1 < static_cast<int>(hs.size())) {
    const double den = v[k - 1] - 2 * v[k] + v[k + 1];
    if (maximum ? den < 0 : den > 0) h += std::clamp(0.5 * (v[k - 1] - v[k + 1]) / den, -0.5, 0.5) * (hs[1] - hs[0]);
  }
  return h;
}

// The sweep's search over n candidate heights: every third one and the last first, then the
// neighbours of the best until the best has both of its neighbours (each batch in parallel; every
// score is the same whichever thread computes it). eval(i) computes height i's score, value(i)
// reads it (larger is better; the first of equal values wins). Returns the best index; *done marks
// the heights evaluated.
template <class Eval, class Value>
int coarse_to_fine(int n, Eval eval, Value value, std::vector<char>* done) {
  done->assign(n, 0);
  std::vector<int> batch;
  for (int i = 0; i < n; i += 3) batch.push_back(i);
  if (batch.back() != n - 1) batch.push_back(n - 1);
  for (;;) {
    tbb::parallel_for(size_t(0), batch.size(), [&](size_t b) { eval(batch[b]); });
    for (int i : batch) (*done)[i] = 1;
    int k = -1;
    for (int i = 0; i < n; ++i)
      if ((*done)[i] && (k < 0 || value(i) > value(k))) k = i;
    batch.clear();
    for (int j : {k - 1, k + 1})
      if (j >= 0 && j < n && !(*done)[j]) batch.push_back(j);
    if (batch.empty()) return k;
  }
}

// The cross-validated sweep over the heights hs (cue (a) alone): each height's score, the least
// error's height refined by a parabola, and at that height the paired t and the error ratio.
struct CvSweep {
  std::vector<CvScore> scores;
  int k = 0;
  double height = 0, t = 0, ratio = 1;
  int partial_probes = 0;
  nlohmann::json json() const {
    return {{"error", scores[k].err}, {"no_layer_error", scores[k].base}, {"ratio", ratio}, {"paired_t", t},
            {"partial_probes", partial_probes},
            {"height", height}, {"lowest_height_error", scores[0].err}};
  }
};
// The cross-validated error is flat over the occluders' heights and jumps by 10-20% between
// neighbouring heights (each height's grids snap the views to different cells), so its least value
// is a draw: on four captures of builtin:hard_plate (plate at 282 mm), with the old cut or this
// one, it fell at 113-353 mm, and the layers below 120 mm barely improved the stage irradiance. The
// least value of the error averaged over each height's neighbours, kCvSmoothSteps each side (6% of
// the light's height), fell at 250-309 mm on all four with either cut (2 steps: 133 mm on one of
// them; 4 steps: 279-309 mm). docs/occluders.md.
constexpr int kCvSmoothSteps = 3;
std::vector<double> moving_mean(const std::vector<double>& v, int half) {
  const int n = static_cast<int>(v.size());
  std::vector<double> out(v.size());
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - half), b = std::min(n - 1, i + half);
    double sum = 0;
    for (int j = a; j <= b; ++j) sum += v[j];
    out[i] = sum / (b - a + 1);
  }
  return out;
}

CvSweep cross_validated_sweep(const Sweep& sw, const std::vector<double>& hs, double H, Progress* bar) {
  const auto views = support_views(sw);
  const auto fold = checkerboard(sw.probe_xy, sw.spacing);
  // The probes whose views of the light are partly blocked (an occluder's edge crosses the light):
  // the only ones that tell heights apart (docs/occluders.md).
  int partial = 0;
  for (size_t p = 0; p < views.size(); ++p) {
    double b = 0;
    for (const auto& v : views[p]) b += v.a;
    if (b > 0 && b < views[p].size()) {
      ++partial;
      spdlog::debug("occluders: cluster {} probe {} at ({:.1f}, {:.1f}): {} of {} views blocked", sw.cluster, p,
                    sw.probe_xy[p].x, sw.probe_xy[p].y, b, views[p].size());
    }
  }
  std::vector<NearestProbeRaster> rasters;
  for (int f = 0; f < 2; ++f) {
    std::vector<char> active(fold.size());
    for (size_t p = 0; p < fold.size(); ++p) active[p] = fold[p] == f;
    rasters.push_back(neighbour_raster(sw, std::move(active)));
  }
  CvSweep r;
  r.partial_probes = partial;
  // Every height, in parallel (each score is the same whichever thread computes it). Not the
  // agreement sweep's coarse-to-fine search: the error is flat and noisy over the occluders' heights
  // (docs/occluders.md), and on hard_plate's 4-spp capture that search stops at 250 mm (t 3.66)
  // where the full sweep's least error is at 353 mm (t 3.79, threshold 3.68).
  r.scores.resize(hs.size());
  tbb::parallel_for(size_t(0), hs.size(), [&](size_t i) {
    r.scores[i] = cv_score(sw, fold, rasters, views, hs[i], H);
    if (bar) bar->advance();
  });
  std::vector<double> raw;
  for (const auto& s : r.scores) raw.push_back(s.err);
  const std::vector<double> errors = moving_mean(raw, kCvSmoothSteps);
  r.k = static_cast<int>(std::min_element(errors.begin(), errors.end()) - errors.begin());
  const int k = r.k;
  const auto& sc = r.scores;
  r.height = refined_height(hs, errors, k, /*maximum=*/false);
  r.t = paired_t(sc[k]);
  r.ratio = sc[k].base > 0 ? sc[k].err / sc[k].base : 1.0;
  return r;
}

// The agreement at every third height, then at the neighbours of the best one until the best has
// both of its neighbours (NaN where not evaluated; *best: the best's index). The agreement over
// height is one broad peak (on builtin:foliage_point 0.43-0.48 from 26 to 180 mm, 0.80 at 306, 0.76
// and 0.77 at 280 and 318), so this finds the full sweep's maximum with 21 of the 48 gathers, and
// the same refined height. One bar unit per candidate height, evaluated or not.
std::vector<double> agreement_sweep(const Sweep& sw, const std::vector<double>& hs, const NearestProbeRaster& nb,
                                    Progress* bar, int* best) {
  const int n = static_cast<int>(hs.size());
  std::vector<double> cs(n, std::nan(""));
  std::vector<char> done;
  *best = coarse_to_fine(
      n,
      [&](int i) {
        const Grid g = sw.grid(hs[i], hs[i] * sw.pixel, 128);
        cs[i] = consensus(sw.gather(hs[i], g, Window::all(g), nb));
        bar->advance();
      },
      [&](int i) { return cs[i]; }, &done);
  bar->advance(n - std::count(done.begin(), done.end(), 1));
  return cs;
}

// The layer at height d, at half a pixel's footprint a cell (step 5); *opaque: its cells below 1/2.
OccluderLayer layer_at(const Sweep& sw, int ci, double d, double H, const OccluderOptions& o,
                       const NearestProbeRaster& nb, int* opaque) {
  const Grid g = sw.grid(d, 0.5 * d * sw.pixel, o.max_cells);
  const int passes = static_cast<int>(std::ceil(sw.spacing * (1 - d / H) / g.cell));
  // Cue (a) alone gathers nothing outside the support's window (support_window): the same layer.
  const Window win = sw.silhouettes ? Window::all(g) : support_window(sw, g, d, passes);
  std::vector<char> reach;
  if (!sw.silhouettes) reach = support_reach(sw, g, d, win);
  const auto st = sw.gather(d, g, win, nb, sw.silhouettes ? nullptr : &reach);
  OccluderLayer l;
  l.cluster = ci, l.height = d, l.origin = g.origin, l.cell = g.cell, l.nx = g.nx, l.ny = g.ny;
  l.consensus = consensus(st);
  std::vector<float> t(st.size(), -1.0f);
  for (size_t c = 0; c < st.size(); ++c)
    if (st[c].n >= 1) t[c] = static_cast<float>(1 - st[c].sum / st[c].n);
  fill_gaps(g, passes, &t, win);
  l.transmittance.resize(st.size());
  *opaque = 0;
  for (size_t c = 0; c < st.size(); ++c) {
    const double v = t[c] < 0 ? 1.0 : t[c];
    l.transmittance[c] = static_cast<uint8_t>(std::lround(255 * std::clamp(v, 0.0, 1.0)));
    *opaque += v < 0.5;
  }
  return l;
}

// bar: one unit per candidate height and one for the final grid.
std::optional<OccluderLayer> reconstruct_cluster(const Sweep& sw, int ci, double H, const OccluderOptions& o,
                                                 nlohmann::json* rep, Progress* bar) {
  // The neighbours of every probe, for the agreement sweep and the final grid: made when first
  // needed (a rejected cross-validated layer needs neither).
  std::optional<NearestProbeRaster> every_probe;
  auto all_probes = [&]() -> const NearestProbeRaster& {
    if (!every_probe) every_probe.emplace(neighbour_raster(sw, {}));
    return *every_probe;
  };
  const std::vector<double> hs = candidate_heights(H, o.heights);
  std::vector<double> cs;
  double d = 0;
  nlohmann::json cvrep;
  bool cv_ok = false;
  if (sw.silhouettes) {
    int k = 0;
    cs = agreement_sweep(sw, hs, all_probes(), bar, &k);
    d = refined_height(hs, cs, k, /*maximum=*/true);
  } else {
    // Cue (a) alone: one probe's views into the light do not overlap its neighbours' at the
    // occluders' height, so there is nothing to agree on; the height is the one whose layer, built
    // from one checkerboard half of the probes, best predicts what the other half sees blocked.
    const CvSweep cv = cross_validated_sweep(sw, hs, H, bar);
    for (const auto& s : cv.scores) cs.push_back(s.err);
    for (size_t i = 0; i < hs.size(); ++i)
      spdlog::debug("occluders: cluster {} cross-validated height {:.1f}: error {:.2f} (no layer {:.0f}, paired t {:.2f})",
                    ci, hs[i], cv.scores[i].err, cv.scores[i].base, paired_t(cv.scores[i]));
    d = cv.height;
    const double min_t = cv_min_t(sw.cap->probes.size(), o.heights);
    cv_ok = cv.t >= min_t && cv.ratio <= kCvMaxErrorRatio;
    cvrep = cv.json();
    cvrep["accepted"] = cv_ok;
    cvrep["min_paired_t"] = min_t;
  }
  nlohmann::json sweep = nlohmann::json::array();
  for (size_t i = 0; i < hs.size(); ++i)
    if (!std::isnan(cs[i])) sweep.push_back({hs[i], cs[i]});
  *rep = {{"cluster", ci}, {"height", d}, {"sweep", sweep},
          {"sweep_score", sw.silhouettes ? "agreement" : "cross_validated_error"}};
  if (!sw.silhouettes) (*rep)["cross_validation"] = cvrep;
  bar->advance();
  // A layer that does not predict the other fold (cross-validated sweep) is not made: the cluster
  // keeps today's samples, and its grid is not gathered.
  if (!sw.silhouettes && !cv_ok) return std::nullopt;
  int opaque = 0;
  OccluderLayer l = layer_at(sw, ci, d, H, o, all_probes(), &opaque);
  rep->update({{"consensus", l.consensus}, {"nx", l.nx}, {"ny", l.ny}, {"cell", l.cell}, {"opaque_cells", opaque}});
  // A handful of dark cells is noise, not an occluder, and no cell seen by two probes is no depth
  // (agreement sweep): the cluster keeps today's samples.
  if (opaque < 4 || (sw.silhouettes && !(l.consensus > 0))) return std::nullopt;
  return l;
}

// The extent (direct/consensus_extent.h) is the union of the probes' views grown by half a pixel's
// footprint f on the light's plane, so it is the emitter grown by about f: a light of side a spans
// about a + f. The shadow's emitter is the extent scaled to a / (a + f), a = sqrt(area) - f.
// f is taken at the median probe's distance (the footprint grows with it; the smaller one here
// erodes less than the grown extent holds).
double emitter_scale(const Capture& cap, const DirectCluster& c) {
  const double f = kPi / cap.height() * median_probe_distance(cap, c.position);
  const double side = std::sqrt(std::max(0.0, c.hull_area));
  return side > f ? 1 - f / side : 0.0;
}

// What the sweep needs of the capture, the same for every cluster.
Sweep capture_sweep(const Capture& cap, const DirectLight& direct, const Background& background, double threshold,
                    const OccluderOptions& o) {
  Sweep sw;
  sw.cap = &cap, sw.background = &background, sw.direct = &direct, sw.threshold = threshold;
  sw.neighbours = o.neighbours;
  sw.pixel = kPi / cap.height();
  for (const auto& p : cap.probes) sw.probe_xy.push_back(cap.plane.to_plane(p.position));
  sw.spacing = median_spacing(sw.probe_xy);
  sw.nearest_probes = NearestProbeIndex(sw.probe_xy);
  Vec2 lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (Vec2 q : sw.probe_xy)
    lo = Vec2(std::min(lo.x, q.x), std::min(lo.y, q.y)), hi = Vec2(std::max(hi.x, q.x), std::max(hi.y, q.y));
  const Vec2 mid = (lo + hi) * 0.5, half = (hi - lo) * (0.5 * o.region_scale);
  sw.region_lo = mid - half, sw.region_hi = mid + half;
  return sw;
}

// The sweep turned to cluster ci: its light, extent and support (the cut is set by the caller).
void aim_at_cluster(Sweep* sw, int ci) {
  const auto& c = sw->direct->clusters()[ci];
  sw->light = c.position;
  sw->extent = c.extent.empty() ? std::vector<Vec3>{c.position} : c.extent;
  sw->cluster = ci;
  sw->lit = LitCut{};
  sw->lit.threshold = sw->threshold;
  sw->support_lo = Vec2(INFINITY, INFINITY), sw->support_hi = Vec2(-INFINITY, -INFINITY);
  for (Vec2 q : c.points)
    sw->support_lo = Vec2(std::min(sw->support_lo.x, q.x), std::min(sw->support_lo.y, q.y)),
    sw->support_hi = Vec2(std::max(sw->support_hi.x, q.x), std::max(sw->support_hi.y, q.y));
}

// A plane parallel to the capture plane must pass between the probes and the whole light at every
// candidate height (the highest is kTopHeight of the cluster's): true for a cluster on a parallel
// plane, and for an oriented one (an extended emitter with a fitted normal) whose extent lies above
// that height, such as a ceiling light resolved at 512x256. A window on a wall is not.
bool above_every_layer(const Capture& cap, const DirectCluster& c, int heights) {
  if (!c.oriented) return true;
  if (c.extent.empty() || heights < 1) return false;
  for (const auto& e : c.extent)
    if (!(dot(e - cap.plane.origin, cap.plane.normal) > kTopHeight * c.height)) return false;
  return true;
}

}  // namespace

OccluderBuildResult build_occluders(const Capture& cap, const DirectLight& direct, double threshold,
                                    const OccluderOptions& o) {
  auto t0 = std::chrono::steady_clock::now();
  OccluderBuildResult r;
  r.report = {{"layers", nlohmann::json::array()}, {"skipped", nlohmann::json::array()}};
  if (direct.empty() || cap.probes.size() < 3) {
    r.direct = direct;
    return r;
  }
  // Units: per cluster its sweep's heights and final grid plus one (the silhouette test; a cluster
  // not swept counts its share at once), one for the unshadowing.
  const int64_t per_cluster = o.heights + 2;
  Progress bar("occluders", per_cluster * static_cast<int64_t>(direct.clusters().size()) + 1, o.progress);
  const Background background(cap);
  Sweep sw = capture_sweep(cap, direct, background, threshold, o);
  for (int ci = 0; ci < static_cast<int>(direct.clusters().size()); ++ci) {
    const auto& c = direct.clusters()[ci];
    // A cluster seen by few probes (a faint or mostly hidden light, render noise) has its support
    // "blocked" for nearly every probe: no layer could be told from that.
    const int min_seeing = std::max<int>(3, static_cast<int>(cap.probes.size() / 4));
    if (!above_every_layer(cap, c, o.heights) || !(c.height > 0) || c.probes_seeing < min_seeing) {
      r.report["skipped"].push_back(ci);
      bar.advance(per_cluster);
      continue;
    }
    aim_at_cluster(&sw, ci);
    const auto [contrast, blocked] = blocked_view_contrast(sw);
    sw.silhouettes = blocked > 0 && contrast < kTrustedContrast;
    // Only cue (a)'s views read the cut: a cluster with no blocked view is not swept (unless for
    // the null's statistic), and at 2048x1024 the cut's lookups are most of a bare light's time.
    if (blocked > 0 || o.cross_validate_every_cluster) sw.lit = lit_cut(sw);
    bar.advance();
    nlohmann::json rep;
    // The null distribution of the cross-validated statistic (docs/occluders.md): the sweep of cue
    // (a) alone on every swept cluster, whatever its cues; it decides nothing.
    nlohmann::json null_cv;
    if (o.cross_validate_every_cluster) {
      Sweep s2 = sw;
      s2.silhouettes = false;
      null_cv = cross_validated_sweep(s2, candidate_heights(c.height, o.heights), c.height, nullptr).json();
    }
    // No view of the light blocked: nothing to reconstruct.
    if (blocked == 0) {
      rep = {{"cluster", ci}, {"opaque_cells", 0}, {"blocked_views", 0}, {"blocked_contrast", contrast},
             {"silhouettes", false}};
      if (!null_cv.is_null()) rep["cross_validation_any"] = null_cv;
      r.report["skipped"].push_back(ci);
      r.report["layers"].push_back(rep);
      bar.advance(per_cluster - 1);
      continue;
    }
    if (auto l = reconstruct_cluster(sw, ci, c.height, o, &rep, &bar)) {
      l->emitter_scale = emitter_scale(cap, c);
      rep["emitter_scale"] = l->emitter_scale;
      r.occluders.layers.push_back(std::move(*l));
      rep["layer"] = true;
    } else {
      r.report["skipped"].push_back(ci);
      rep["layer"] = false;
    }
    rep["blocked_views"] = blocked, rep["blocked_contrast"] = contrast, rep["silhouettes"] = sw.silhouettes;
    if (!null_cv.is_null()) rep["cross_validation_any"] = null_cv;
    r.report["layers"].push_back(rep);
  }
  auto set = std::make_shared<const OccluderSet>(r.occluders);
  r.direct = r.occluders.empty() ? direct : unshadow_samples(direct, set);
  bar.advance();
  bar.done();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

namespace {
// Step 5 for one cluster: per point, the probes whose view of it the layer calls clear lend their
// samples (inverse squared distance, the 4 nearest) to those it calls blocked.
void unshadow_cluster(const CapturePlane& pl, const std::vector<Vec2>& probe_xy, const std::vector<double>& probe_h,
                      const OccluderLayer& layer, DirectCluster* c) {
  const size_t P = probe_xy.size();
  tbb::parallel_for(size_t(0), c->points.size(), [&](size_t v) {
    const Vec3 y = c->frame.from_plane(c->points[v]);
    std::vector<float> t(P);
    std::vector<size_t> clear;
    for (size_t j = 0; j < P; ++j) {
      const Vec3 w = normalize(y - pl.from_plane(probe_xy[j], probe_h[j]));
      t[j] = layer.along(probe_xy[j], probe_h[j], Vec2(dot(w, pl.e1), dot(w, pl.e2)), dot(w, pl.normal));
      if (t[j] >= kClear) clear.push_back(j);
    }
    if (clear.empty()) return;
    Rgb* row = c->samples.data() + v * P;
    const std::vector<Rgb> orig(row, row + P);
    std::vector<std::pair<double, size_t>> near;
    for (size_t j = 0; j < P; ++j) {
      if (t[j] >= kClear) continue;
      near.clear();
      for (size_t k : clear) { const Vec2 dd = probe_xy[k] - probe_xy[j]; near.emplace_back(dot(dd, dd), k); };
      const size_t m = std::min<size_t>(4, near.size());
      std::partial_sort(near.begin(), near.begin() + static_cast<long>(m), near.end());
      Rgb sum;
      double ws = 0;
      for (size_t i = 0; i < m; ++i) {
        const double wgt = 1.0 / (near[i].first + 1e-9);
        sum += orig[near[i].second] * static_cast<float>(wgt), ws += wgt;
      }
      row[j] = sum * static_cast<float>(1.0 / ws);
    }
  });
}
}  // namespace

DirectLight unshadow_samples(const DirectLight& direct, std::shared_ptr<const OccluderSet> occluders) {
  std::vector<DirectCluster> clusters = direct.clusters();
  const auto& pl = direct.plane();
  const auto& xy = direct.probe_xy();
  // The probes lie on the capture plane (least squares): their heights above it are ~0 and the
  // samples were taken there.
  const std::vector<double> h(xy.size(), 0.0);
  for (const auto& l : occluders->layers) unshadow_cluster(pl, xy, h, l, &clusters[l.cluster]);
  DirectLight out(pl, xy, std::move(clusters));
  out.set_occluders(std::move(occluders));
  return out;
}

}  // namespace pf
