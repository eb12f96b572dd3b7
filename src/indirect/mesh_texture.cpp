#include "indirect/mesh_texture.h"

#include <opencv2/photo.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "core/progress.h"

namespace pf {

uint32_t encode_rgb9e5(const Rgb& c) {
  constexpr int N = 9, B = 15;
  constexpr float kMax = 65408.0f;  // (2^9 - 1) / 2^9 * 2^(31 - 15)
  auto clampc = [&](float v) { return std::isfinite(v) ? std::clamp(v, 0.0f, kMax) : 0.0f; };
  float r = clampc(c.r), g = clampc(c.g), b = clampc(c.b);
  float m = std::max(r, std::max(g, b));
  if (m <= 0) return 0;
  int e = std::max(-B - 1, static_cast<int>(std::floor(std::log2(m)))) + 1 + B;
  double denom = std::ldexp(1.0, e - B - N);
  int mm = static_cast<int>(std::floor(m / denom + 0.5));
  if (mm == (1 << N)) denom *= 2, e += 1;
  auto q = [&](float v) { return static_cast<uint32_t>(std::min(511.0, std::floor(v / denom + 0.5))); };
  return q(r) | (q(g) << 9) | (q(b) << 18) | (static_cast<uint32_t>(e) << 27);
}

Rgb decode_rgb9e5(uint32_t v) {
  constexpr int N = 9, B = 15;
  int e = static_cast<int>(v >> 27);
  float s = static_cast<float>(std::ldexp(1.0, e - B - N));
  return {static_cast<float>(v & 511u) * s, static_cast<float>((v >> 9) & 511u) * s,
          static_cast<float>((v >> 18) & 511u) * s};
}

namespace {

struct TexelSample {
  Rgb L;
  float y, w;  // luminance; weight |cos| to the surface's normal, at least 0.05
};

// One probe's view of surface point s with normal n, if it sees s through indirect pixels (the four
// pixels of the bilinear lookup): v is the unit direction from the probe to s.
std::optional<TexelSample> view_of(const Capture& cap, const PixelMasks& masks, size_t k, const Vec3& v,
                                   const Vec3& n) {
  const Probe& p = cap.probes[k];
  const SphereMap& pm = cap.map;
  const Vec2 xy = pm.coordinates(p.rotated ? p.world_from_camera.transposed() * v : v);
  if (k < masks.size() && !masks[k].empty()) {
    const SphereMap::Taps t = pm.taps(xy.x, xy.y);
    const auto& m = masks[k];
    const size_t PW = static_cast<size_t>(pm.width());
    if (m[t.y0 * PW + t.x0] || m[t.y0 * PW + t.x1] || m[t.y1 * PW + t.x0] || m[t.y1 * PW + t.x1]) return std::nullopt;
  }
  const Rgb L = pm.lookup_xy(p.image, xy.x, xy.y);
  return TexelSample{L, luminance(L), static_cast<float>(std::max(std::abs(dot(n, v)), 0.05))};
}

// The views of s by its nearest `limit` probes that see it (ties by index). `order` is scratch.
void gather_views(const Capture& cap, const PixelMasks& masks, const MeshTracer& tracer, const Vec3& s,
                  const Vec3& n, size_t limit, std::vector<std::pair<double, size_t>>& order,
                  std::vector<TexelSample>& samples) {
  samples.clear();
  order.clear();
  for (size_t k = 0; k < cap.probes.size(); ++k) {
    const Vec3 e = s - cap.probes[k].position;
    order.emplace_back(dot(e, e), k);
  }
  // Only the nearest few are usually visited: they are sorted first (the same order a full sort
  // gives: the pairs are distinct), the rest only if the texel runs past them. A full sort per
  // texel cost 1.8 s of the 9.9 s stage at 196 probes (nothing measurable at 81).
  size_t sorted = order.size();
  if (limit < order.size()) {
    sorted = std::min(order.size(), 2 * limit);
    const auto mid = order.begin() + static_cast<std::ptrdiff_t>(sorted);
    std::nth_element(order.begin(), mid, order.end());
    std::sort(order.begin(), mid);
  }
  // Candidates in that order, a packet of up to 16 occlusion rays at a time (as many as are still
  // wanted): the same samples as one ray after another, traced together.
  size_t j = 0;
  while (samples.size() < limit && j < order.size()) {
    const int want = static_cast<int>(std::min<size_t>(16, limit - samples.size()));
    int nb = 0;
    size_t ks[16];
    Vec3 os[16], vs[16];
    double tf[16];
    for (; nb < want && j < order.size(); ++j) {
      if (j == sorted) std::sort(order.begin() + static_cast<std::ptrdiff_t>(j), order.end()), sorted = order.size();
      const auto [d2, k] = order[j];
      const double dist = std::sqrt(d2);  // length(s - p), already squared for the order
      if (dist <= 0) continue;
      ks[nb] = k, os[nb] = cap.probes[k].position, vs[nb] = (s - os[nb]) / dist, tf[nb] = dist * (1 - 1e-3);
      ++nb;
    }
    bool blocked[16];
    tracer.occluded16(os, vs, tf, nb, blocked);
    for (int b = 0; b < nb; ++b)
      if (!blocked[b])
        if (auto v = view_of(cap, masks, ks[b], vs[b], n)) samples.push_back(*v);
  }
}

// The weighted mean of the samples within a factor `agreement` of their median luminance, and how
// many it used; nothing when no weight is left.
std::optional<std::pair<Rgb, int>> agreeing_mean(const std::vector<TexelSample>& samples, double agreement) {
  if (samples.empty()) return std::nullopt;
  std::vector<float> ys(samples.size());
  for (size_t k = 0; k < samples.size(); ++k) ys[k] = samples[k].y;
  std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
  const float med = ys[ys.size() / 2];
  Rgb sum;
  double wsum = 0;
  int used = 0;
  for (const auto& smp : samples) {
    if (med > 0 && (smp.y > med * agreement || smp.y < med / agreement)) continue;
    sum += smp.L * smp.w;
    wsum += smp.w;
    ++used;
  }
  if (wsum <= 0) return std::nullopt;  // (median 0 with positive samples cannot leave wsum 0: median kept)
  return std::make_pair(sum / static_cast<float>(wsum), used);
}

// Inpaints each channel of the texels not `valid` (Telea) on a copy padded across the seam, so holes
// at the edge wrap.
void inpaint_holes(Image& tex, const std::vector<uint8_t>& valid, int radius) {
  const int W = tex.width, H = tex.height;
  const int pad = std::min(W, std::max(8, 4 * radius));
  cv::Mat1b hole(H, W + 2 * pad);
  cv::Mat1f chan(H, W + 2 * pad), outc;
  for (int r = 0; r < H; ++r)
    for (int c = -pad; c < W + pad; ++c) hole(r, c + pad) = valid[size_t(r) * W + ((c % W) + W) % W] ? 0 : 255;
  for (int ch = 0; ch < 3; ++ch) {
    for (int r = 0; r < H; ++r)
      for (int c = -pad; c < W + pad; ++c) chan(r, c + pad) = tex.at(((c % W) + W) % W, r)[ch];
    cv::inpaint(chan, hole, outc, radius, cv::INPAINT_TELEA);
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c)
        if (!valid[size_t(r) * W + c]) tex.at(c, r)[ch] = std::max(0.0f, outc.at<float>(r, c + pad));
  }
}

}  // namespace

Image project_texture(const Capture& cap, const PixelMasks& masks, const TriMesh& mesh,
                      const MeshTracer& tracer, const Vec3& centre, const TextureOptions& opts,
                      TextureStats* stats) {
  const int W = opts.width > 0 ? opts.width : cap.width();
  const int H = opts.height > 0 ? opts.height : cap.height();
  SphereMap tex_map(Projection::Equirect, W, H);
  Image tex(W, H);
  std::vector<uint8_t> valid(size_t(W) * H, 0);
  std::vector<int> nsamples(size_t(W) * H, 0);
  const size_t limit = opts.max_probes > 0 ? static_cast<size_t>(opts.max_probes) : cap.probes.size();
  // Tiles of texels: a tile is a patch of the surface, which each probe sees in a small window of
  // its image. Probes in a scratch file (capture/capture.h) give their pages back after each group
  // of tiles, so the process holds the windows of a few tiles, not the capture (rows of texels were
  // bands of every probe: half the capture at once).
  constexpr int kTile = 32;
  const int tx = (W + kTile - 1) / kTile, ty = (H + kTile - 1) / kTile;
  const int group = probes_spilled(cap) ? 8 : tx * ty;
  Progress bar("indirect: texture", tx * ty, opts.progress);
  for (int g0 = 0; g0 < tx * ty; g0 += group) {
    tbb::parallel_for(g0, std::min(tx * ty, g0 + group), [&](int tile) {
      std::vector<TexelSample> samples;
      std::vector<std::pair<double, size_t>> order;
      const int c0 = tile % tx * kTile, r0 = tile / tx * kTile;
      for (int r = r0; r < std::min(H, r0 + kTile); ++r)
        for (int c = c0; c < std::min(W, c0 + kTile); ++c) {
          Vec3 d = tex_map.pixel_direction(c, r);
          MeshHit hit;
          if (!tracer.intersect(centre, d, 0, std::numeric_limits<double>::infinity(), &hit)) continue;
          const Vec3 s = centre + d * hit.t;
          const auto& t = mesh.triangles[hit.triangle];
          const Vec3 n = normalize(cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]));
          gather_views(cap, masks, tracer, s, n, limit, order, samples);
          const auto mean = agreeing_mean(samples, opts.agreement);
          if (!mean) continue;
          tex.at(c, r) = mean->first;
          valid[size_t(r) * W + c] = 1;
          nsamples[size_t(r) * W + c] = mean->second;
        }
      bar.advance();
    });
    release_probe_pages(cap);
  }
  bar.done();
  const size_t filled = std::count(valid.begin(), valid.end(), 0);
  if (filled > 0 && filled < valid.size()) inpaint_holes(tex, valid, opts.inpaint_radius);
  if (stats) {
    stats->texels = valid.size();
    stats->filled = filled;
    double s = 0;
    for (int n : nsamples) s += n;
    stats->mean_samples = valid.empty() ? 0 : s / valid.size();
  }
  return tex;
}

}  // namespace pf
