#include "direct/direct_rays.h"

#include <tbb/parallel_for.h>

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
          if (rr < 0 || rr >= H) continue;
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
  std::vector<DirectRays> per(cap.probes.size());
  tbb::parallel_for(size_t(0), cap.probes.size(), [&](size_t i) {
    if (split.masks.empty() || split.masks[i].empty()) return;
    std::vector<int> labels;
    int n = label_components(split.masks[i], W, H, wrap, &labels);
    if (n == 0) return;
    // The pixels of each component in ascending order (from the mask's set pixels, so the whole
    // label image is not read again).
    std::vector<std::vector<int>> members(n);
    const auto& mask = split.masks[i];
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
    auto& out = per[i];
    const Probe& pr = cap.probes[i];
    for (int b = 0; b < n; ++b) {
      DirectBlob blob;
      blob.probe = static_cast<int>(i);
      blob.seed_pixel = members[b].front();
      blob.first = out.rays.size();
      double wsum = 0;
      Vec2 ms;
      for (int k : members[b]) {
        int c = k % W, r = k / W;
        DirectRay ray;
        ray.probe = static_cast<int>(i);
        ray.pixel = k;
        ray.dir = pr.pixel_direction(cap.map, c, r);
        ray.L = pr.image.pixels[k];
        ray.solid_angle = static_cast<float>(cap.map.pixel_solid_angle(c, r));
        blob.power += ray.L * ray.solid_angle;
        double cn = dot(ray.dir, pl.normal);
        blob.min_cos = std::min(blob.min_cos, cn);
        if (cn > 1e-6) {
          double wgt = luminance(ray.L) * ray.solid_angle;
          ms = ms + Vec2(dot(ray.dir, pl.e1), dot(ray.dir, pl.e2)) * (wgt / cn);
          wsum += wgt;
        }
        out.rays.push_back(ray);
      }
      blob.count = out.rays.size() - blob.first;
      if (wsum > 0) blob.slope = ms * (1.0 / wsum);
      double var = 0, cmean = 0;
      for (size_t k = blob.first; k < out.rays.size(); ++k) {
        const auto& ray = out.rays[k];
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
      double omega = out.rays[blob.first].solid_angle;
      blob.pixel_slope = std::sqrt(omega) / std::pow(cmean, 1.5);
      out.blobs.push_back(blob);
    }
  });
  // One allocation and a parallel copy (appending probe by probe reallocated and copied tens of
  // MB several times on a large capture).
  DirectRays all;
  std::vector<size_t> off(per.size() + 1, 0);
  for (size_t i = 0; i < per.size(); ++i) off[i + 1] = off[i] + per[i].rays.size();
  all.rays.resize(off.back());
  tbb::parallel_for(size_t(0), per.size(), [&](size_t i) {
    std::copy(per[i].rays.begin(), per[i].rays.end(), all.rays.begin() + static_cast<std::ptrdiff_t>(off[i]));
    std::vector<DirectRay>().swap(per[i].rays);
  });
  for (size_t i = 0; i < per.size(); ++i)
    for (auto b : per[i].blobs) {
      b.first += off[i];
      all.blobs.push_back(b);
    }
  return all;
}

}  // namespace pf
