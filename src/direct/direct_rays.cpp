#include "direct/direct_rays.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace pf {

int label_components(const std::vector<uint8_t>& mask, int W, int H, bool wrap, std::vector<int>* labels) {
  labels->assign(mask.size(), -1);
  int n = 0;
  std::vector<int> stack;
  const int N = W * H;
  for (int k = 0; k < N; ++k) {
    // Direct pixels are a few percent of an image: skip empty runs of the mask 8 bytes at a time.
    if (k % 8 == 0) {
      while (k + 8 <= N) {
        uint64_t word;
        std::memcpy(&word, mask.data() + k, 8);
        if (word != 0) break;
        k += 8;
      }
      if (k >= N) break;
    }
    if (!mask[k] || (*labels)[k] >= 0) continue;
    (*labels)[k] = n;
    stack.push_back(k);
    while (!stack.empty()) {
      int p = stack.back();
      stack.pop_back();
      int c = p % W, r = p / W;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!dr && !dc) continue;
          int rr = r + dr, cc = c + dc;
          if (rr < 0 || rr >= H) {
            // Across the pole (equirect): the first (last) row's pixels at phi and phi + pi touch
            // there, so a light straight above a probe is one blob, not two.
            if (!wrap) continue;
            rr = r, cc = c + W / 2 + dc;
          }
          if (cc < 0 || cc >= W) {
            if (!wrap) continue;
            cc = (cc + W) % W;
          }
          int q = rr * W + cc;
          if (mask[q] && (*labels)[q] < 0) {
            (*labels)[q] = n;
            stack.push_back(q);
          }
        }
    }
    ++n;
  }
  return n;
}

DirectRays extract_direct_rays(const Capture& cap, const SplitResult& split) {
  const int W = cap.width(), H = cap.height();
  const bool wrap = cap.map.projection() == Projection::Equirect;
  const auto& pl = cap.plane;
  // Every direct pixel is one ray, and probe i's rays fill [off[i], off[i + 1]) of one allocation,
  // written in place: rays gathered per probe and then copied together were held twice (heaptrack:
  // 590 MB for 250 MB of rays on 81 probes of 2048x1024 under a large window).
  const size_t np = cap.probes.size();
  auto has_mask = [&](size_t i) { return !split.masks.empty() && !split.masks[i].empty(); };
  std::vector<size_t> off(np + 1, 0);
  for (size_t i = 0; i < np; ++i)
    off[i + 1] = off[i] + (has_mask(i) ? static_cast<size_t>(std::count(split.masks[i].begin(), split.masks[i].end(), true))
                                       : 0);
  DirectRays all;
  all.rays.resize(off.back());
  std::vector<std::vector<DirectBlob>> blobs(np);
  tbb::parallel_for(size_t(0), np, [&](size_t i) {
    if (!has_mask(i)) return;
    // A byte a pixel for this probe only (the split keeps bits: at a byte a pixel every probe's
    // mask was 411 MB of a 196-probe 2048x1024 build).
    const std::vector<uint8_t> mask = to_byte_mask(split.masks[i]);
    std::vector<int> labels;
    int n = label_components(mask, W, H, wrap, &labels);
    if (n == 0) return;
    // The pixels of each component in ascending order (from the mask's set pixels, so the whole
    // label image is not read again).
    std::vector<std::vector<int>> members(n);
    for (int k = 0; k < W * H; ++k) {
      if (k % 8 == 0) {
        while (k + 8 <= W * H) {
          uint64_t word;
          std::memcpy(&word, mask.data() + k, 8);
          if (word != 0) break;
          k += 8;
        }
        if (k >= W * H) break;
      }
      if (mask[k] && labels[k] >= 0) members[labels[k]].push_back(k);
    }
    auto& rays = all.rays;
    size_t next = off[i];
    const Probe& pr = cap.probes[i];
    for (int b = 0; b < n; ++b) {
      DirectBlob blob;
      blob.probe = static_cast<int>(i);
      blob.seed_pixel = members[b].front();
      blob.first = next;
      double wsum = 0;
      Vec2 ms;
      for (int k : members[b]) {
        int c = k % W, r = k / W;
        DirectRay ray;
        ray.probe = static_cast<int>(i);
        ray.pixel = k;
        ray.dir = pr.pixel_direction(cap.map, c, r);
        ray.L = pr.image[k];
        ray.solid_angle = static_cast<float>(cap.map.pixel_solid_angle(c, r));
        blob.power += ray.L * ray.solid_angle;
        double cn = dot(ray.dir, pl.normal);
        blob.min_cos = std::min(blob.min_cos, cn);
        if (cn > 1e-6) {
          double wgt = luminance(ray.L) * ray.solid_angle;
          ms = ms + Vec2(dot(ray.dir, pl.e1), dot(ray.dir, pl.e2)) * (wgt / cn);
          wsum += wgt;
        }
        rays[next++] = ray;
      }
      blob.count = next - blob.first;
      if (wsum > 0) blob.slope = ms * (1.0 / wsum);
      double var = 0, cmean = 0;
      for (size_t k = blob.first; k < next; ++k) {
        const auto& ray = rays[k];
        double cn = dot(ray.dir, pl.normal);
        cmean += std::max(cn, 1e-6);
        if (cn <= 1e-6 || wsum <= 0) continue;
        Vec2 s = Vec2(dot(ray.dir, pl.e1), dot(ray.dir, pl.e2)) * (1.0 / cn) - blob.slope;
        var += luminance(ray.L) * ray.solid_angle * dot(s, s);
      }
      blob.slope_radius = wsum > 0 ? std::sqrt(var / wsum) : 0;
      cmean /= static_cast<double>(blob.count);
      // A pixel of solid angle O seen at elevation cos c spans about sqrt(O)/c^1.5 in slope units
      // (the footprint on a plane at unit height, sqrt of its area O/c^3).
      double omega = rays[blob.first].solid_angle;
      blob.pixel_slope = std::sqrt(omega) / std::pow(cmean, 1.5);
      blobs[i].push_back(blob);
    }
    pr.image.release_pages();
  });
  for (const auto& probe_blobs : blobs) all.blobs.insert(all.blobs.end(), probe_blobs.begin(), probe_blobs.end());
  return all;
}

}  // namespace pf
